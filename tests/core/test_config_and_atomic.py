import os

import pytest

from toolkit.atomic import atomic_path, write_json_atomic
from toolkit.config import RunConfig
from toolkit.errors import ConfigError


def test_config_round_trip_toml_and_yaml(tmp_path):
    (tmp_path / "a.toml").write_text('mode = "ep"\nparticles = 20\nseed = 3\n')
    (tmp_path / "a.yaml").write_text("mode: ep\nparticles: 20\nseed: 3\n")
    a = RunConfig.load(tmp_path / "a.toml")
    b = RunConfig.load(tmp_path / "a.yaml")
    assert a == b and a.mode == "ep" and a.particles == 20
    assert RunConfig.from_dict(a.to_dict()) == a


@pytest.mark.parametrize(
    "text, needle",
    [("mode: xp\n", "mode must be one of"), ("particles: 0\n", "particles"), ("bogus: 1\n", "unknown keys ['bogus']"), ("- 1\n", "mapping")],
)
def test_config_errors_name_the_problem(tmp_path, text, needle):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=None) as e:
        RunConfig.load(p)
    assert needle in str(e.value)


def test_atomic_file_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    write_json_atomic(target, {"a": 1})
    assert target.read_text().strip().startswith("{")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash")
    assert '"a": 1' in target.read_text()
    assert sorted(os.listdir(tmp_path)) == ["out.json"]


def test_atomic_dir_replaces_only_when_complete(tmp_path):
    target = tmp_path / "ds"
    with atomic_path(target, is_dir=True) as tmp:
        (tmp / "x").write_text("1")
    assert (target / "x").read_text() == "1"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target, is_dir=True) as tmp:
            (tmp / "y").write_text("2")
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    assert not (target / "y").exists()
