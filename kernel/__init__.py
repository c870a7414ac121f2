"""safeconfirm's trusted kernel: validation, arbitration and the four-state machine (standard library only)."""
from kernel.arbiter import Arbiter, Decision, Verdict
from kernel.config import CellConfig, ConfigError
from kernel.severity import Reason, ReasonCode, Severity

__all__ = ["Arbiter", "CellConfig", "ConfigError", "Decision", "Reason", "ReasonCode", "Severity", "Verdict"]
