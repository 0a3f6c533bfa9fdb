import json

import cv2

from toolkit.cli import main


def test_record_command(tmp_path, capsys):
    out = tmp_path / "r.mcap"
    rc = main(["sim", "record", "--world", "outdoor-exploratory", "--out", str(out), "--duration", "0.43", "--width", "64",
               "--height", "48", "--compressed", "--instruction", "t=0.1:go to the crackers box", "--json", "--quiet"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["format"] == "mcap" and s["frames"] == 7 and s["messages"]["/instruction"] == 1
    assert out.is_file()


def test_record_bad_instruction_is_a_clean_error(tmp_path, capsys):
    rc = main(["sim", "record", "--out", str(tmp_path / "x.bag"), "--instruction", "retrieve the ball"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "t=SECONDS:text" in err and "Traceback" not in err
    assert not (tmp_path / "x.bag").exists()


def test_world_and_render_commands(tmp_path, capsys):
    f = tmp_path / "w.yaml"
    assert main(["sim", "world", "--seed", "3", "--template", "outdoor", "--out", str(f)]) == 0
    assert main(["sim", "validate", str(f)]) == 0
    png = tmp_path / "v.png"
    dpng = tmp_path / "d.png"
    assert main(["sim", "render", "--world-file", str(f), "--pose", "2,10,0", "--out", str(png), "--depth-out", str(dpng),
                 "--width", "80", "--height", "60", "--boxes"]) == 0
    assert cv2.imread(str(png)).shape == (60, 80, 3)
    assert cv2.imread(str(dpng), cv2.IMREAD_UNCHANGED).dtype.name == "uint16"
    out = capsys.readouterr().out
    assert "ok: generated-outdoor-3" in out and f"wrote {png}" in out


def test_worlds_lists_bundled(capsys):
    assert main(["sim", "worlds"]) == 0
    out = capsys.readouterr().out
    assert "indoor-controlled" in out and "outdoor-exploratory" in out


def test_render_refuses_one_path_for_colour_and_depth(tmp_path, capsys):
    png = tmp_path / "v.png"
    rc = main(["sim", "render", "--pose", "2,2,0", "--out", str(png), "--depth-out", str(tmp_path / "." / "v.png"),
               "--width", "80", "--height", "60"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--depth-out" in err and "same file as --out" in err and "Traceback" not in err
    assert not png.exists()
