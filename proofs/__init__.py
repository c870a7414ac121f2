"""safeconfirm: proofs."""
