"""The live view (DESIGN §8 "Live view"): what the kernel judged, drawn for people.

Untrusted composition, off the decision path: nothing here can change a decision. ``kernel_adapter`` is the one place
that reads kernel internals; ``drawing`` turns its result into a plain JSON description that both the PNG maps of
``make demo`` (``workcell.plots``) and the web page draw; ``follower`` keeps a shadow arbiter in step with the
records of an audit log or a live feed; ``live`` and ``server`` serve the read-only page.
"""
