"""The thermal world: 8-14 um radiometry (``radiometry``), emissivities by material
(``materials``), people, ovens, lamps, AC units and warm air as MJCF bodies (``objects``) and
the registry of every geom's temperature and emissivity (``scene``).

May import: ``cyborgsim.constants`` and ``cyborgsim.schema``.
"""
