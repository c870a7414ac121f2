"""Adapters as processes (DESIGN §8): perception adapters fed from recordings or a camera, sending claims to
``safeconfirm serve`` over UDP, one claim per datagram.

UNTRUSTED composition, like the adapters it drives: nothing here decides. Every process

- stamps each claim with ``time.monotonic_ns()`` read when the frame is taken (the host clock ``serve`` runs on,
  DESIGN §8 "One clock");
- numbers its claims with an epoch that is new at every process start (``transport.new_epoch``: whole seconds of the
  monotonic clock, strictly increasing across restarts on one host) and a sequence from 0;
- seals each claim with the integrity mode and key its source has in the cell file (``transport.ClaimStamper``).

Modules: ``transport`` (UDP URLs, the sender, epoch, stamping), ``recording`` (the recording directory format and
its player), ``kinds`` (one small loop per adapter kind), ``snapshots`` (the depth adapter's blob boxes handed to a
gated person detector in its own process).
"""
