"""Build hook: a wheel carries the trained models and the corpus inside the package, as ``toolkit/_data``.

Everything else about the package is in pyproject.toml. ``toolkit.resources`` finds the data there in
an installed wheel, and beside the package in a source checkout (editable installs copy nothing).
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

DATA = ("models", "corpus")  # top-level folders of the repository that the wheel carries
SKIP = shutil.ignore_patterns("__pycache__", ".*", "*.pyc", "*.tmp")


class build_py_with_data(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout itself
        root = Path(__file__).resolve().parent
        for name in DATA:
            src, dst = root / name, Path(self.build_lib) / "toolkit" / "_data" / name
            if src.is_dir():
                if dst.exists():
                    shutil.rmtree(dst)
                shutil.copytree(src, dst, ignore=SKIP)


setup(cmdclass={"build_py": build_py_with_data})
