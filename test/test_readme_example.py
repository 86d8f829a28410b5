"""The README's impact_rig example, run as written (the plugin's fixture, a real rig)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _example() -> str:
    text = README.read_text()
    match = re.search(
        r"<!-- impact_rig example -->\s*```python\n(.*?)```\s*<!-- end impact_rig example -->",
        text,
        re.S,
    )
    assert match, "the README lost its impact_rig example"
    return match.group(1)


def test_readme_example_runs(impact_rig) -> None:
    namespace: dict = {}
    exec(compile(_example(), str(README), "exec"), namespace)
    tests = [f for name, f in namespace.items() if name.startswith("test_")]
    assert len(tests) == 1
    tests[0](impact_rig)
