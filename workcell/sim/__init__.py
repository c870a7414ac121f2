"""Simulated sensors for tests and the end-to-end simulator (seed 001 cell): a virtual depth camera, rendered
people for the HOG detector, and a UWB tag stream with seed 001 Table 3's statistics.

- ``workcell.sim.depth_camera``: ``Room``, ``Box``, ``Cylinder``, ``person``, ``trolley``, ``DepthNoise``,
  ``DepthCamera`` (``render`` -> ``DepthFrame`` with the XYZ point cloud and its ground truth).
- ``workcell.sim.rgb_people``: ``render_people``, ``draw_person``, ``person_free_frame``.
- ``workcell.sim.rtls_stream``: ``TABLE3``, ``TagStream`` (readings in the RTLS frame, seeded, deterministic).
"""
