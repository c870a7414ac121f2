"""safeconfirm: workcell."""
