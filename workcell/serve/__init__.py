"""The live arbiter (``safeconfirm serve``) and its own datagrams; docs/SERVE.md."""
