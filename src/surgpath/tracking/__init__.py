"""surgpath.tracking: from microscope video to instrument motion.

Modules (import them directly; this package imports nothing heavy):

- ``video``: :class:`~surgpath.tracking.video.VideoReader`, frame-exact cached video access.
- ``render`` (+ ``render_eye``, ``render_tool``): synthetic microscope videos with ground truth.
- ``trackers``, ``reflections``, ``session``, ``kinematics``: box tracking, reflection
  removal, tracking sessions with corrections, and trajectories from tracked boxes.
"""
