"""Pure geometry that only the adapters (and the simulator) use: omni-directional unwrap, stereo triangulation,
scan-line stereo. Standard library only, but outside the trusted base: ``kernel/`` never imports it (DESIGN §2)."""
