"""Shared fixtures: the repository root and the `iorac` binary (IORAC_BIN, default
target/release/iorac)."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def iorac_bin():
    path = pathlib.Path(os.environ.get("IORAC_BIN", ROOT / "target" / "release" / "iorac"))
    if not path.exists():
        pytest.fail(f"the iorac binary {path} is missing: cargo build --release -p iorac-cli")
    return str(path)


def short_scenario(root, tmp_path, source, duration_s, name=None):
    """A copy of a scenario file with `[timing] duration_s` replaced and without its
    `[metrics]` and `[analysis]` tables (their windows fit the full duration), written to
    tmp_path with its model paths made absolute (the CLI and Python read the same file)."""
    source = root / source
    base = source.parent
    table = ""
    lines = []
    for line in source.read_text().splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            table = stripped.strip("[]")
        if table.split(".")[0] in ("metrics", "analysis"):
            continue
        if table == "timing" and stripped.startswith("duration_s"):
            line = f"duration_s = {duration_s!r}"
        if table == "models" and '"' in stripped:
            key, rel = stripped.split("=")[0].strip(), stripped.split('"')[1]
            line = f'{key} = "{(base / rel).resolve()}"'
        lines.append(line)
    path = tmp_path / (name or source.name)
    path.write_text("\n".join(lines) + "\n")
    return path
