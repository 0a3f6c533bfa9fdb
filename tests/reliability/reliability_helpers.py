"""CLI helpers of the reliability tests."""

from __future__ import annotations

from toolkit.cli import main


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    """Run ``aptk ARGV`` in this process: (exit status, stdout, stderr). An unexpected exception
    propagates, which fails the test (the CLI's contract: one line, exit 2, no traceback)."""
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(rc: int, err: str, *needles: str) -> None:
    lines = [l for l in err.splitlines() if l.strip() and "libpng" not in l]
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("aptk: error: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
