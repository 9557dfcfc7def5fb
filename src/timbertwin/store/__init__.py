"""The digital twin's store: designs, demonstrations, skills, cells, campaigns,
executions (request, verdict, ground truth, metrics, time series), assemblies and
events, in SQLite by default or any SQLAlchemy database.

```python
from timbertwin.store import open_store

with open_store("runs.db") as store:
    campaign = store.find_campaign("c1") or store.get_campaign(
        store.create_campaign("c1", config, seed=0, n_planned=100))
    done = store.completed_executions(campaign.id)
```

See ``docs/store.md``.
"""

from timbertwin.store._core import DuplicateRecordError, RecordNotFoundError
from timbertwin.store._engine import DEFAULT_DB_ENV, DEFAULT_URL
from timbertwin.store._json import from_jsonable, to_jsonable
from timbertwin.store.migrate import head_revision
from timbertwin.store.records import (
    COMPLETED_STEP_STATUSES,
    AssemblyRecord,
    CampaignRecord,
    CampaignSummary,
    CellRecord,
    DemonstrationRecord,
    DesignRecord,
    EventRecord,
    ExecutionRecord,
    SkillRecord,
    StepRecord,
)
from timbertwin.store.store import Store, open_store

__all__ = [
    "COMPLETED_STEP_STATUSES",
    "DEFAULT_DB_ENV",
    "DEFAULT_URL",
    "AssemblyRecord",
    "CampaignRecord",
    "CampaignSummary",
    "CellRecord",
    "DemonstrationRecord",
    "DesignRecord",
    "DuplicateRecordError",
    "EventRecord",
    "ExecutionRecord",
    "RecordNotFoundError",
    "SkillRecord",
    "StepRecord",
    "Store",
    "from_jsonable",
    "head_revision",
    "open_store",
    "to_jsonable",
]
