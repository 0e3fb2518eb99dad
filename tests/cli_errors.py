"""The command line's usage-error rule, as the tests check it: exit 2, nothing on stdout, and
one stderr line ``PREFIX: error: ...`` (no traceback) holding every needle."""

from __future__ import annotations


def assert_one_line_error(code: int, out: str, err: str, prefix: str, *needles: str) -> None:
    assert code == 2, (code, err)
    assert out == ""
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"{prefix}: error: "), err
    for needle in needles:
        assert needle in err, (needle, err)
