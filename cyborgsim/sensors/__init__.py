"""The backpack's sensors (world side): the MEMS IMU (``imu``) and the 32 x 32 thermopile camera
(``thermal_camera``, its ray-casting and rendering backends ``camera_backends``, and a
free-standing mount for studies ``camera_rig``).

May import: ``worlds``, ``body`` and below; ``controllers`` (the sample types and, for the
estimator benchmark, the on-board estimators).
"""
