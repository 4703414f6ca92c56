"""had_lightning: HAD (Human Anatomy Diffusion) full-body motion from three 6-DoF trackers.

Plain networks live in ``models``, diffusion math in ``diffusion``, geometry in
``geometry``, data in ``data``, protocol metrics in ``metrics`` and ``evaluation``;
``training`` wraps them in Lightning. ``python -m had_lightning --help`` lists commands.
"""

__version__ = "0.1.0"
