"""mocapflow: an extensible workbench for processing motion-capture data.

Layers (each depends only on those listed before it):
``quaternion`` → ``lifting`` → ``analysis`` → ``data`` → ``io`` → ``flow`` →
``nodes`` → ``plugins`` → ``server``/``cli``. See ``docs/architecture.md``.
"""

__version__ = "0.1.0"
