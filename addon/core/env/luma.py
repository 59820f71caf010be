"""Rec. 709 luminance weights: the one constant the exact model's reference
(probe_reference) shares with the light extraction (lights.py), in a module of its own so
that the reference images' cache key (cli/_bench_accuracy.REFERENCE_MODULES) does not follow
every edit of the extraction."""

import numpy as np

#: Y = 0.2126 R + 0.7152 G + 0.0722 B (ITU-R BT.709).
LUMA = np.array([0.2126, 0.7152, 0.0722])
