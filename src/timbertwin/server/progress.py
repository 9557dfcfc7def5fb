"""What the server reports of a campaign, whichever runs it (a thread or a process)."""

from __future__ import annotations

from typing import Any

from timbertwin.experiments.campaign import DEFAULT_ARMS
from timbertwin.server.jsonio import to_jsonable

__all__ = ["DEFAULT_ARMS", "CampaignProgress"]


class CampaignProgress:
    """Status, executions done of the total, the summary or the error of one campaign.

    Shared by :class:`~timbertwin.server.runner.CampaignRun` (a thread of the server) and
    :class:`~timbertwin.server.worker.CampaignProcess` (a worker process), so that both
    answer ``GET /api/campaign`` alike.
    """

    def __init__(self, options: dict[str, Any]) -> None:
        self.options = options
        self.status = "running"
        self.done = 0
        self.total = int(options.get("n", 100)) * len(options.get("arms", DEFAULT_ARMS))
        self.summary: Any = None
        self.error: str | None = None

    def state(self) -> dict[str, Any]:
        return {
            "name": self.options.get("name"),
            "status": self.status,
            "done": self.done,
            "total": self.total,
            "error": self.error,
            "summary": to_jsonable(self.summary),
        }
