"""safeconfirm: kernel."""
