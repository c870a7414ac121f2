"""safeconfirm: models."""
