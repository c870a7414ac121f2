"""safeconfirm: perception_adapters."""
