"""Procedural training and evaluation terrains (the paper, section III-A-1).

A terrain is a 512 x 512 px heightmap of 10 m x 10 m (10/512 m/px, about 2 cm)
made of sums of 2-D simplex noise at several periods and amplitudes, with
features (bumps, holes, steps, grooves) made by applying scalar functions to
noise values. One feature's weight ramps from 0 to 1 along x and another's along
y (:func:`modulation_weights`), so every map is flat ground at ``(x, y) = (0, 0)``
and hardest at the far corner ``(10, 10)``: a single map spans easy to hard.
Heights are in metres, ground level is 0, and the frame is the one of
:mod:`travlib.heightmap` (``heights_m[iy, ix]``, row 0 = y smallest).

Families
--------
Each family draws its parameters (periods, heights, thresholds) from the config's
seed; the range is the bound on any map's heights (the robot is 29 cm tall).

===========  ============================================================  ================
family       what it has                                                   height range [m]
===========  ============================================================  ================
bumps        bumps up to 50 cm protruding from flat ground (exactly 0      0 .. 0.5
             elsewhere); taller along y, denser along x
holes        holes up to 60 cm deep, steep walls, flat bottoms;            -0.6 .. 0
             deeper along y, denser along x
slope_rocks  a slope rising 0.5-1.5 m along x with undulations steepening  0 .. 2.8
             along x (past 40 deg), rocks up to 50 cm growing along y
steps        terraces: relief growing along x and y, ``floor``-quantised   0 .. 1.6
             into flat treads and risers of 6-30 cm
rails        grooves 20-32 cm wide and up to 30 cm deep along curved       -0.3 .. 0
             lines, one set deepening along x, the other along y
bars         straight bars across x or y (blocks or rounded speed bumps)   0 .. 0.3
             up to 30 cm, each of its own height, taller towards the far
             edge
hills        rocks (period 0.3-0.6 m, up to 56 cm) along x plus hills      -1.28 .. 1.28
             (period 2-4.5 m, up to 2 m of relief) along y
rough        gravel and stones (period 0.1-0.5 m) along x, lumps           -0.48 .. 0.48
             (0.6-1.5 m) along y
mixed        families mixed on one map: 40 % of ``hills`` plus three of    -1.412 .. 1.312
             bumps, holes, rails, bars
===========  ============================================================  ================

``extra_components`` of a :class:`TerrainConfig` add noise terms on top, widening
the range by their amplitudes.

Named sets
----------
:func:`terrain_set` gives the 30 ``"training"`` and 10 ``"evaluation"`` configs
(seeds 1000+i and 2000+i, never shared), cycling through the families.

Examples
--------
>>> from travlib.terrain import TerrainConfig, generate_terrain, terrain_set
>>> hm = generate_terrain(TerrainConfig("bumps", seed=1))
>>> hm.shape, hm.resolution_m
((512, 512), 0.01953125)
>>> len(terrain_set("training")), len(terrain_set("evaluation"))
(30, 10)

Imports: :mod:`travlib.heightmap`, :mod:`travlib.config` and :mod:`travlib.errors` only (numpy and
scipy); the simulator, the classifiers and the maps use it.
"""

from . import _families  # noqa: F401  (registers the built-in families)
from ._config import TerrainConfig
from ._generate import generate_terrain
from ._noise import NoiseComponent, modulation_weights, noise_sum, simplex_noise
from ._registry import FAMILIES, Canvas, TerrainFamily, get_family, register_family
from ._sets import SET_FAMILIES, SET_SIZES, generate_set, terrain_set

__all__ = [
    "FAMILIES", "SET_FAMILIES", "SET_SIZES", "Canvas", "NoiseComponent", "TerrainConfig", "TerrainFamily",
    "generate_set", "generate_terrain", "get_family", "modulation_weights", "noise_sum", "register_family",
    "simplex_noise", "terrain_set",
]
