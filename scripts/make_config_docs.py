"""Regenerate docs/configuration.md from the schema: python scripts/make_config_docs.py"""

from pathlib import Path

from stocoll.config import describe_parameters

HEADER = """# Configuration reference

A configuration is a TOML file with the sections below (or a shipped preset:
`stocoll presets`). Every key is optional; unknown keys are errors. The same
structure is accepted as a dict by `stocoll.config.load_config`, and any key
can be overridden on the command line: `--set numerics.time_step=5e-4`.

Schedules (`output.*` entries such as `statistics`) take an integer (every N
steps; 0 is off) or a table `{ every = N, every_time = seconds, start_time = seconds }`.

Generated from the schema by `scripts/make_config_docs.py`.

| parameter | unit | default | allowed | meaning |
|---|---|---|---|---|
"""


ROOT = Path(__file__).resolve().parents[1]


def render() -> str:
    """The text of docs/configuration.md, from the schema."""
    rows = []
    for line in describe_parameters().splitlines():
        head, desc = line.split(": ", 1)
        name, rest = head.split(" [", 1)
        unit, rest = rest.split("] default=", 1)
        default, allowed = rest.rsplit(" allowed=", 1)
        rows.append(f"| `{name}` | {unit} | `{default}` | {allowed} | {desc} |")
    return HEADER + "\n".join(rows) + "\n"


def main():
    (ROOT / "docs" / "configuration.md").write_text(render())


if __name__ == "__main__":
    main()
