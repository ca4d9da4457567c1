"""Build a controller by name from a task file's parameter mapping.

    build_controller("hqp", robot, {"levels": [...], "backend": "proxsuite"}, "controllers.hqp")

``name`` in :data:`CONTROLLER_TYPES`; ``params`` the parsed YAML mapping (or None for the
defaults) validated by the controller's config dataclass, errors naming ``path``.
"""

from __future__ import annotations

from typing import Any

from kssf_qp.controllers.config import HqpConfig, NoneConfig, PinvConfig
from kssf_qp.errors import ConfigError

CONTROLLER_TYPES = ("none", "pinv", "hqp")


def build_controller(name: str, robot: Any, params: dict | None = None,
                     path: str = "controller", bank_factory=None) -> Any:
    """A :class:`~kssf_qp.controllers.base.Controller` for ``robot``."""
    if name == "none":
        from kssf_qp.controllers.none import NoneController

        return NoneController(robot, NoneConfig.from_config(params, path))
    if name == "pinv":
        from kssf_qp.controllers.pinv import PinvController

        return PinvController(robot, PinvConfig.from_config(params, path), bank_factory)
    if name == "hqp":
        from kssf_qp.controllers.hqp import HqpController

        try:
            return HqpController(robot, HqpConfig.from_config(params, path), bank_factory)
        except ConfigError as exc:  # task-level errors raised while building, re-rooted
            if exc.path.startswith("levels"):
                raise ConfigError(f"{path}.{exc.path}", exc.message) from None
            raise
    raise ConfigError(path, f"unknown controller {name!r}; one of {', '.join(CONTROLLER_TYPES)}")
