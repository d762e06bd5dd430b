"""Campaign errors: one line naming the file (or command-line option), the line and the field."""

from __future__ import annotations

from ..scenario.errors import ScenarioError

__all__ = ["CampaignError"]


class CampaignError(ScenarioError):
    """An invalid campaign file, command-line value or result folder.

    ``str(err)`` is ``FILE:LINE: field.path: message``; line 0 means the file as
    a whole. Command-line options (``--until``) are shown without a line.

    >>> str(CampaignError("c.toml", 4, "campaign.replications", "got 0 (expected a whole number >= 1)"))
    'c.toml:4: campaign.replications: got 0 (expected a whole number >= 1)'
    >>> str(CampaignError("--only", 0, "", "no design point 'x'"))
    "--only: no design point 'x'"
    """

    def __str__(self) -> str:
        where = self.file if self.file.startswith("-") else f"{self.file}:{self.line}"
        return f"{where}: {self.field}: {self.message}" if self.field else f"{where}: {self.message}"
