"""Generate the key reference of docs/campaigns.md from the campaign file's models.

The tables of a campaign file are typed models (:mod:`factory.campaign.schema`); this
module renders each one's keys with their type, unit, default and description, and
the bounds, the same way :mod:`factory.scenario.docgen` renders a scenario's, so the
reference can never drift from the code. The generated part of docs/campaigns.md
sits between the ``BEGIN``/``END`` markers below.

    python -m factory.campaign.docgen docs/campaigns.md          # rewrite the reference
    python -m factory.campaign.docgen --check docs/campaigns.md  # exit 1 if out of date
"""

from __future__ import annotations

from pathlib import Path

from ..scenario import docgen
from .schema import (
    MAX_BOUND,
    MAX_CONDITIONS,
    MAX_DESIGN_POINTS,
    MAX_FACTORS,
    MAX_FAULTS,
    MAX_HORIZON_S,
    MAX_REPLICATIONS,
    MAX_SEED,
    RESERVED_COLUMNS,
    CampaignTable,
    ConditionTable,
    FactorTable,
    FaultSetTable,
    MissionTable,
)

__all__ = ["BEGIN", "END", "main", "render_reference", "update_file"]

BEGIN = "<!-- BEGIN GENERATED CAMPAIGN KEY REFERENCE (python -m factory.campaign.docgen docs/campaigns.md) -->"
END = "<!-- END GENERATED CAMPAIGN KEY REFERENCE -->"


def _number(n: int) -> str:
    """``10^18`` for a power of ten, else ``1,234``.

    >>> _number(10**15), _number(10_000)
    ('10^15', '10^4')
    >>> _number(2500)
    '2,500'
    """
    text = str(n)
    if text.startswith("1") and set(text[1:]) == {"0"}:
        return f"10^{len(text) - 1}"
    return f"{n:,}"


def render_reference() -> str:
    """The generated key reference of a campaign file (Markdown)."""
    lines: list[str] = [BEGIN, "", "## Key reference", ""]
    lines += docgen.model_table(CampaignTable, "`[campaign]`")
    lines += docgen.model_table(FactorTable, "`[[factors]]`")
    lines += docgen.model_table(FaultSetTable, "`[[fault_sets]]`")
    lines += docgen.model_table(MissionTable, "`[mission]`")
    lines += docgen.model_table(ConditionTable, "`[mission]` `require` entries")
    lines += [
        "### Bounds",
        "",
        "Checked when the campaign is loaded, before anything runs (one-line error, exit code 2):",
        "",
        f"* replications per design point: 1 to {MAX_REPLICATIONS:,} (the file and `--replications`);",
        f"* design points (factor values x fault sets): at most {MAX_DESIGN_POINTS:,}; "
        f"factors: at most {MAX_FACTORS:,}; faults in a fault set: at most {MAX_FAULTS:,}; "
        f"mission conditions: 1 to {MAX_CONDITIONS:,};",
        f"* `until` and `warmup`: at most 100 years ({MAX_HORIZON_S:,} s; the file and `--until`);",
        f"* `seed`: 0 to {_number(MAX_SEED)} (every replication's seed fits a 64-bit integer);",
        f"* mission bounds: finite numbers, |min|, |max| <= {_number(MAX_BOUND)};",
        "* factor values: whatever the scenario accepts for the key (each value and each design point is "
        "loaded with the scenario, with the scenario's own bounds);",
        "* factor names: not a column of the results (" + ", ".join(f"`{c}`" for c in RESERVED_COLUMNS) + ").",
        "",
        END,
    ]
    return "\n".join(lines) + "\n"


def update_file(path: Path, check: bool = False) -> bool:
    """Rewrite the generated part of ``path``; with ``check``, only compare. True if up to date."""
    return docgen.update_file(path, check, render=render_reference, begin=BEGIN, end=END)


def main(argv: list[str] | None = None) -> int:
    """``python -m factory.campaign.docgen [--check] FILE``; returns the exit code."""
    return docgen.command(argv, "python -m factory.campaign.docgen", update_file, "campaign key reference")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
