"""Worlds the insects walk in: arenas (``arenas``), the lean MuJoCo loop (``physics``), the
dm_control composer task (``composer``), the fast 2-D kinematic world and its IMU fit
(``kinematic``, ``kinematic_imu_fit``), the experimenter's guiding hand (``experimenter``) and
the thermal world (``thermal``: radiometry, materials, objects, the temperature registry).

May import: ``body`` and below; ``controllers.api`` (the kinematic world's observations).
"""
