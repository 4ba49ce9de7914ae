"""pyproject.toml lists every package, so a wheel (not only an editable install) has them all."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_package_directory_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(config["tool"]["setuptools"]["packages"])
    mapping = config["tool"]["setuptools"]["package-dir"]
    found = set()
    for package, folder in mapping.items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base).parts
            found.add(".".join((package, *rel)))
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"


def test_every_listed_package_exists_and_the_studies_sit_above_the_stages():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    listed = config["tool"]["setuptools"]["packages"]
    mapping = config["tool"]["setuptools"]["package-dir"]

    def folder(package: str) -> Path:
        head = max((p for p in mapping if package == p or package.startswith(p + ".")), key=len)
        rest = package[len(head) :].lstrip(".").split(".") if package != head else []
        return ROOT / mapping[head] / Path(*rest)

    stale = [p for p in listed if not (folder(p) / "__init__.py").is_file()]
    assert not stale, f"pyproject.toml lists packages that do not exist: {stale}"
    assert {"goalbayes.studies", "goalbayes.studies.completion"} <= set(listed)
    assert "goalbayes.symbols.completion" not in listed
