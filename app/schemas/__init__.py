"""Request and response models of the REST API, one module per resource (mirroring
``app/routes``). They are the OpenAPI document (/docs, /openapi.json): requests are parsed
and validated with them, once, and answers are made of them.

Map contents are checked again, semantically, by ``planner_core.formats.json_maps`` and
options by ``planner_core.options``: the models give the shapes and the service's limits,
the library the meaning. The service's limits (queries per batch, sources × targets,
robots, time budgets) come from its settings, passed as validation context
(``{"settings": Settings}``).
"""
from .common import *  # noqa: F401,F403
from .fleet import *  # noqa: F401,F403
from .fleets import *  # noqa: F401,F403
from .jobs import *  # noqa: F401,F403
from .maps import *  # noqa: F401,F403
from .meta import *  # noqa: F401,F403
from .plan import *  # noqa: F401,F403
