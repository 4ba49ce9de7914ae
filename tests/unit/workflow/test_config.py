"""Experiment configs: nested tables, field descriptions, TOML round trips, the goal grid,
and the one-line errors of unreadable files."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from goalbayes.workflow import (
    ConfigError,
    DemonstrationConfig,
    ExperimentConfig,
    config_from_mapping,
    config_hash,
    field_docs,
    load_config,
    regular_grid,
    toml_from_config,
)


@dataclasses.dataclass(frozen=True)
class Variant:
    """A variant.

    Attributes:
        k: Neighbours.
        label: Its name.
    """

    k: int = 10
    label: str = "base"

    def __post_init__(self):
        if self.k < 1:
            raise ConfigError(f"k must be >= 1, got {self.k}")


@dataclasses.dataclass(frozen=True)
class Cfg(ExperimentConfig):
    """A config.

    Attributes:
        n: How many, over two
            lines of text.
        variants: The variants.
    """

    n: int = 2
    rate: float = dataclasses.field(default=0.5, metadata={"doc": "A rate in (0, 1]."})
    variants: tuple[Variant, ...] = (Variant(), Variant(5, "small"))
    base: Variant = Variant()
    note: str | None = None


def test_nested_dataclasses_from_tables_and_back(tmp_path):
    text = toml_from_config(Cfg())
    assert text.index("[[variants]]") > text.index("n = 2")  # tables after the scalars
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert load_config(Cfg, path) == Cfg()
    path.write_text('n = 3\n[[variants]]\nk = 7\nlabel = "x"\n[base]\nk = 2\n')
    cfg = load_config(Cfg, path)
    assert cfg.variants == (Variant(7, "x"),) and cfg.base == Variant(2)
    path.write_text("[[variants]]\nk = 0\n")
    with pytest.raises(ConfigError, match=r"variants\[0\]: k must be >= 1"):
        load_config(Cfg, path)
    path.write_text("[[variants]]\nkk = 1\n")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) kk in variants\[0\]"):
        load_config(Cfg, path)


def test_field_docs_from_metadata_and_docstrings():
    docs = field_docs(Cfg)
    assert docs["n"] == "How many, over two lines of text."
    assert docs["rate"] == "A rate in (0, 1]."
    assert docs["seed"].startswith("Root seed")  # inherited from the base's docstring
    assert docs["note"] == ""
    text = toml_from_config(Cfg(), comments=True)
    assert "# How many, over two lines of text.\nn = 2" in text
    assert "# The variants.\n[[variants]]" in text


def test_demonstration_config():
    cfg = DemonstrationConfig()
    assert cfg.goal_failed == 0.0 and cfg.goal_achieved == cfg.theta_min
    assert cfg.demo_body().theta_min == cfg.theta_min
    with pytest.raises(ConfigError, match="theta_min"):
        DemonstrationConfig(theta_min=4.0)
    with pytest.raises(ConfigError, match="backend"):
        DemonstrationConfig(backend="gpu")
    assert "noise_std" in field_docs(DemonstrationConfig)


def test_config_hash_of_a_config_and_of_its_dict():
    assert config_hash(Cfg(), length=10) == config_hash(Cfg().to_dict(), length=10)
    assert config_hash(Cfg()) != config_hash(Cfg(n=3))


def test_regular_grid_and_its_size_limit():
    np.testing.assert_array_equal(regular_grid(0.05, 0.9), np.round(np.arange(19) * 0.05, 10))
    assert len(regular_grid(0.3, 0.9)) == 4
    with pytest.raises(ValueError, match="step"):
        regular_grid(0.0, 1.0)
    with pytest.raises(ValueError, match=r"9,000,000,001 points.*use a step of at least"):
        regular_grid(1e-10, 0.9)  # refused before allocating 72 GB


def test_unknown_keys_and_types_name_the_key():
    with pytest.raises(ConfigError, match="unknown config key"):
        config_from_mapping(Cfg, {"zzz": 1})
    with pytest.raises(ConfigError, match="variants must be of type"):
        config_from_mapping(Cfg, {"variants": [1]})


def test_unreadable_config_files_are_one_line_errors_naming_the_file(tmp_path):
    """Issue 15: a BOM, binary content or a directory gave a bare codec error or Errno 21."""
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbfn = 4\n")  # Windows editors' "UTF-8 with BOM"
    assert load_config(Cfg, bom).n == 4
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"n = 1\n\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match=r"binary.toml is not UTF-8 text \(byte 0xff"):
        load_config(Cfg, binary)
    nul = tmp_path / "nul.toml"
    nul.write_bytes(b"n = 1\x00\n")
    with pytest.raises(ConfigError, match="nul.toml is binary"):
        load_config(Cfg, nul)
    with pytest.raises(ConfigError, match=r"is a directory, not a file") as info:
        load_config(Cfg, tmp_path)
    assert "Errno" not in str(info.value)
    with pytest.raises(ConfigError, match="missing.toml does not exist"):
        load_config(Cfg, tmp_path / "missing.toml")
