"""Planted-fault campaign (``make faults``, ``python -m proofs.faults``; docs/FAULTS.md).

A fault is one small change at a named code site -- a statement deleted, a comparison flipped or shifted, a branch
forced, a boolean operand dropped, a check skipped for one claim kind, one threshold swapped for another -- applied
to a temporary copy of the repository, never to the working tree. For each fault the runner reports whether the
proofs (``python -m proofs``, restricted to the proof units that execute the faulted function) and whether the tests
(the test files that execute it, ``pytest -x``) fail on it.

* ``proofs/faults/catalogue.toml``: the requirement -> functions registry and the hand-written faults;
* ``proofs.faults.sites``: locating a site and applying a fault to source text (patches and AST rewrites);
* ``proofs.faults.reach``: which proof units and test files execute which function (measured, not guessed);
* ``proofs.faults.units``: ``python -m proofs`` cut into units that can run alone;
* ``proofs.faults.campaign``: the runner.
"""
