"""Output files (``plot --out``, ``simulate --plot``, ``export --out``; cli/render.py): written
whole through a temporary file and a rename, modes from the umask, devices, FIFOs, directories
and symbolic links refused (exit 2, one stderr line naming the path and the fix), the format
from the extension, nothing left half-written on any error.

No test touches a system device: a character device is a replica made with ``os.mknod`` in
``tmp_path`` (the test is skipped where that is not permitted).
"""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hoverkit.alloc import OptionError, load_vehicle
from hoverkit.cli import render
from hoverkit.cli.render import check_output_path, check_plot_path, write_atomically

PNG = b"\x89PNG\r\n\x1a\n"

# (command line before the output option, the option); each writes one file
WRITERS = [
    (["plot", "quadrotor-x"], "--out"),
    (["simulate", "quadrotor-x", "--duration", "0.05", "--ideal"], "--plot"),
    (["export", "quadrotor-x", "--px4"], "--out"),
]
WRITER_IDS = ["plot", "simulate", "export"]


def assert_refused(code: int, out: str, err: str, path: Path, what: str) -> None:
    """Exit 2, nothing on stdout, one stderr line naming the path, what it is and a fix."""
    assert code == 2, err
    assert out == ""
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert str(path) in err and what in err and "give" in err, err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def char_device_replica(path: Path) -> Path:
    """A replica of /dev/full (char device 1:7) at ``path``, or skip where mknod is refused."""
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 7))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot create a character device here ({exc})")
    return path


def assert_same_rotors(back, original) -> None:
    """The same rotors: ids, bounds, spins, drag ratios exactly; F1, F2 to 1e-15 (PX4 stores
    axes, which import normalises: the last bit of an axis may change)."""
    assert back.ids == original.ids
    assert [(r.thrust, r.spin, r.drag_to_thrust, r.reversible) for r in back.rotors] == [
        (r.thrust, r.spin, r.drag_to_thrust, r.reversible) for r in original.rotors
    ]
    np.testing.assert_allclose(back.force_matrix, original.force_matrix, rtol=0, atol=1e-15)
    np.testing.assert_allclose(back.moment_matrix, original.moment_matrix, rtol=0, atol=1e-15)


def run_script(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """The installed console script in a child process (a FIFO must never block the tests)."""
    script = Path(sys.executable).with_name("hoverkit")
    return subprocess.run(
        [str(script), *map(str, args)], capture_output=True, text=True, timeout=timeout
    )


# --- what is written ------------------------------------------------------------------------------


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_new_file_mode_follows_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        write_atomically(tmp_path / "f.txt", "x\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "f.txt").stat().st_mode) == 0o666 & ~umask
    assert render._umask() == old  # reading the umask left it as it was


def test_replaced_file_keeps_its_mode_and_gets_the_new_content(tmp_path):
    target = tmp_path / "f.txt"
    target.write_text("old\n")
    target.chmod(0o640)
    write_atomically(target, "new\n")
    assert target.read_text() == "new\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert leftovers(tmp_path) == []


def test_text_is_written_as_utf8(tmp_path):
    write_atomically(tmp_path / "f.txt", "quadrotör Ωμέγα\n")
    assert (tmp_path / "f.txt").read_bytes() == "quadrotör Ωμέγα\n".encode()


@pytest.mark.parametrize(("argv", "option"), WRITERS, ids=WRITER_IDS)
def test_commands_write_with_umask_modes(cli, tmp_path, argv, option):
    target = tmp_path / ("out.png" if argv[0] != "export" else "airframe")
    old = os.umask(0o027)
    try:
        code, _, err = cli(*argv, option, target)
    finally:
        os.umask(old)
    assert code == 0, err
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert leftovers(tmp_path) == []


# --- what is refused ------------------------------------------------------------------------------


@pytest.mark.parametrize(("argv", "option"), WRITERS, ids=WRITER_IDS)
def test_character_device_is_refused_and_untouched(cli, tmp_path, argv, option):
    device = char_device_replica(tmp_path / ("full.png" if argv[0] != "export" else "full"))
    before = os.lstat(device)
    code, out, err = cli(*argv, option, device)
    assert_refused(code, out, err, device, "character device")
    after = os.lstat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino
    assert sorted(p.name for p in tmp_path.iterdir()) == [device.name]


@pytest.mark.parametrize(("argv", "option"), WRITERS, ids=WRITER_IDS)
def test_fifo_is_refused_without_blocking(tmp_path, argv, option):
    fifo = tmp_path / ("pipe.png" if argv[0] != "export" else "pipe")
    os.mkfifo(fifo)
    result = run_script(*argv, option, fifo, timeout=60)  # opening the FIFO would hang
    assert_refused(result.returncode, result.stdout, result.stderr, fifo, "FIFO")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == [fifo.name]


@pytest.mark.parametrize(("argv", "option"), WRITERS, ids=WRITER_IDS)
def test_directory_is_refused(cli, tmp_path, argv, option):
    folder = tmp_path / ("d.png" if argv[0] != "export" else "d")
    folder.mkdir()
    code, out, err = cli(*argv, option, folder)
    assert_refused(code, out, err, folder, "directory")
    assert folder.is_dir() and list(folder.iterdir()) == []


@pytest.mark.parametrize(("argv", "option"), WRITERS, ids=WRITER_IDS)
@pytest.mark.parametrize("dangling", [False, True], ids=["to-a-file", "dangling"])
def test_symlink_is_refused_and_kept(cli, tmp_path, argv, option, dangling):
    """Links are never written through nor replaced: the message names the target to give."""
    name = "real.png" if argv[0] != "export" else "real"
    target = tmp_path / name
    if not dangling:
        target.write_bytes(b"old")
    link = tmp_path / ("link.png" if argv[0] != "export" else "link")
    link.symlink_to(name)
    code, out, err = cli(*argv, option, link)
    assert_refused(code, out, err, link, "symbolic link")
    assert str(target) in err  # the path to give instead
    assert link.is_symlink() and os.readlink(link) == name
    if dangling:
        assert not target.exists()
    else:
        assert target.read_bytes() == b"old"
    assert leftovers(tmp_path) == []


def test_symlinked_folder_is_fine(tmp_path):
    """Only the last component is checked: a folder reached through a link is written into."""
    (tmp_path / "real").mkdir()
    (tmp_path / "via").symlink_to("real")
    write_atomically(tmp_path / "via" / "f.txt", "x")
    assert (tmp_path / "real" / "f.txt").read_text() == "x"


def test_refusal_comes_before_the_work(tmp_path, monkeypatch):
    """A refused --plot costs nothing: the simulation never runs."""
    import hoverkit.cli.sim_commands as sim_commands

    def boom(*args, **kwargs):
        raise AssertionError("simulated although the plot path is refused")

    monkeypatch.setattr(sim_commands, "simulate", boom)
    (tmp_path / "d.png").mkdir()
    from hoverkit.cli.main import main

    assert main(["simulate", "quadrotor-x", "--plot", str(tmp_path / "d.png")]) == 2


def test_check_output_path_accepts_new_and_regular_files(tmp_path):
    assert check_output_path(tmp_path / "new.png") == tmp_path / "new.png"
    (tmp_path / "old.png").write_bytes(b"x")
    assert check_output_path(tmp_path / "old.png", "--out") == tmp_path / "old.png"


# --- the format follows the extension -------------------------------------------------------------


@pytest.mark.parametrize("name", ["r.jpg", "r.jpeg", "r.eps", "r", "r.png.txt"])
@pytest.mark.parametrize(("argv", "option"), WRITERS[:2], ids=WRITER_IDS[:2])
def test_plots_in_other_formats_are_refused(cli, tmp_path, argv, option, name):
    """Plots are PNG, SVG or PDF by the extension: no data is written under a name promising
    another format."""
    code, out, err = cli(*argv, option, tmp_path / name)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert ".png, .svg, .pdf" in err and "give" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("name", "magic"),
    [("r.png", PNG), ("R.PNG", PNG), ("r.svg", b"<?xml"), ("r.PDF", b"%PDF-")],
)
def test_plot_formats_follow_the_extension_in_any_case(cli, tmp_path, name, magic):
    code, _, err = cli("plot", "quadrotor-x", "--out", tmp_path / name)
    assert code == 0, err
    assert (tmp_path / name).read_bytes().startswith(magic)


def test_check_plot_path_names_a_png_fix():
    with pytest.raises(OptionError, match=r"give e\.g\. r\.png"):
        check_plot_path("r.jpg", "--plot")


@pytest.mark.parametrize("name", ["quad", "quad.txt", "quad.sh", "quad.px4", "4001_quad"])
def test_export_airframe_script_names(cli, tmp_path, name):
    target = tmp_path / name
    code, _, err = cli("export", "tilted-hexarotor", "--px4", "--out", target)
    assert code == 0, err
    text = target.read_text()
    assert "param set-default CA_ROTOR_COUNT 6" in text
    assert_same_rotors(load_vehicle(target, mass=2.0), load_vehicle("tilted-hexarotor"))


def test_export_params_file_is_qgroundcontrol_format(cli, tmp_path):
    target = tmp_path / "hexa.params"
    code, out, err = cli("export", "tilted-hexarotor", "--px4", "--out", target, "--json")
    assert code == 0, err
    assert '"file_format": "params"' in out
    lines = [ln for ln in target.read_text().splitlines() if not ln.startswith("#")]
    assert lines and all(len(ln.split("\t")) == 5 and ln.startswith("1\t1\t") for ln in lines)
    assert "param set" not in target.read_text()
    assert_same_rotors(load_vehicle(target, mass=2.0), load_vehicle("tilted-hexarotor"))


@pytest.mark.parametrize("name", ["v.toml", "v.json", "v.png", "v.csv"])
def test_export_other_extensions_are_refused(cli, tmp_path, name):
    code, out, err = cli("export", "tilted-hexarotor", "--px4", "--out", tmp_path / name)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "not a PX4 format" in err and ".params" in err
    assert list(tmp_path.iterdir()) == []


# --- nothing half-way -----------------------------------------------------------------------------


@pytest.mark.parametrize("stage", ["fsync", "replace"])
def test_disk_full_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, stage):
    target = tmp_path / "f.txt"
    target.write_text("old\n")

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(render.os, stage, full)
    with pytest.raises(OptionError, match="No space left") as info:
        write_atomically(target, "new\n" * 1000, "--out")
    assert str(target) in str(info.value) and "\n" not in str(info.value)
    assert target.read_text() == "old\n"
    assert leftovers(tmp_path) == []


def test_interrupt_while_writing_leaves_nothing(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(render.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_atomically(tmp_path / "f.png", b"data")
    assert list(tmp_path.iterdir()) == []


def test_failing_command_writes_nothing(cli, tmp_path, monkeypatch):
    """A command that fails while writing exits 2 and leaves the old plot whole."""
    target = tmp_path / "f.png"
    target.write_bytes(b"old")

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(render.os, "replace", full)
    code, out, err = cli("plot", "quadrotor-x", "--out", target)
    assert code == 2 and out == "" and err.count("\n") == 1 and str(target) in err
    assert target.read_bytes() == b"old"
    assert leftovers(tmp_path) == []


def test_missing_folder_is_refused(cli, tmp_path):
    target = tmp_path / "missing" / "f.png"
    code, out, err = cli("plot", "quadrotor-x", "--out", target)
    assert code == 2 and out == "" and err.count("\n") == 1 and "cannot write" in err
    assert not (tmp_path / "missing").exists()
