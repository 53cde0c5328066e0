"""Analysis shared by studies and runs: signal processing (``signals``), motion regimes and
what the estimators make of them (``regimes``), grid coverage (``coverage``) and the thermal
frame mosaic and video (``thermal_mosaic``).

May import: ``scenario`` and below; ``controllers``.
"""
