import subprocess
import sys

from toolkit.cli import main
from toolkit.errors import AptkError


def test_help_lists_areas(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "usage: aptk" in out


def test_user_errors_exit_2_without_traceback(tmp_path):
    bad = tmp_path / "w.yaml"
    bad.write_text("name: x\nenvironment: moon\n")
    proc = subprocess.run([sys.executable, "-m", "toolkit", "sim", "validate", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "environment" in proc.stderr


def test_aptk_error_is_an_exception_with_message():
    e = AptkError("what, where, what to do")
    assert str(e) == "what, where, what to do"
