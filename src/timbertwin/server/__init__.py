"""``timbertwin serve``: the twin on the network (needs ``pip install 'timbertwin[server]'``).

* :func:`create_app`: the FastAPI app (the paper's services, plans, assemblies,
  campaigns, the store's records, the as-built structure, the live stream, the page);
* :func:`serve`: run it with uvicorn;
* :class:`ServerConfig`: host, port, database, token, ``allow_motion``, limits.

See docs/server.md.
"""

from __future__ import annotations

from timbertwin.server.app import create_app
from timbertwin.server.config import ServerConfig
from timbertwin.server.serve import serve

__all__ = ["ServerConfig", "create_app", "serve"]
