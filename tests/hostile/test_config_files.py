"""Config files a hostile user gives (issue 26): devices, pipes, loops, huge files, deep
nesting. Each is one ConfigError line that says what the path is, never a hang, unbounded
memory or a RecursionError."""

from __future__ import annotations

import os

import pytest

from goalbayes.workflow.config import ConfigError, ExperimentConfig, load_config


def _refused(path, *needles):
    with pytest.raises(ConfigError) as info:
        load_config(ExperimentConfig, path)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for n in needles:
        assert n in msg, msg
    return msg


def test_dev_zero_is_a_device_not_an_endless_read():
    """`--config /dev/zero` grew memory without bound."""
    _refused("/dev/zero", "/dev/zero", "is a device")


def test_fifo_is_named_not_opened(tmp_path):
    """A FIFO as config blocked forever (nobody writes to it)."""
    fifo = tmp_path / "c.toml"
    os.mkfifo(fifo)
    _refused(fifo, "named pipe")


def test_symlink_loop_and_broken_link_are_not_missing_files(tmp_path):
    loop = tmp_path / "loop.toml"
    loop.symlink_to(loop)
    _refused(loop, "symbolic link loop")
    broken = tmp_path / "broken.toml"
    broken.symlink_to(tmp_path / "gone.toml")
    _refused(broken, "broken symbolic link")
    _refused(tmp_path / "missing.toml", "does not exist")


def test_huge_file_is_refused_by_size(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(17 * 2**20)  # sparse: 17 MiB of zeros, no disk used
    _refused(big, "larger than 16 MiB")


@pytest.mark.parametrize("opening, closing", [("a = [", "]"), ("a = {b = ", "}")])
def test_deep_nesting_is_one_line(tmp_path, opening, closing):
    """A 100 000-deep nested TOML gave `unexpected RecursionError`."""
    path = tmp_path / "deep.toml"
    depth = 100_000
    if "{" in opening:
        path.write_text("a = " + "{b = " * depth + "1" + "}" * depth + "\n")
    else:
        path.write_text("a = " + "[" * depth + "1" + "]" * depth + "\n")
    _refused(path, "too deeply")
