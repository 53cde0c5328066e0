"""Training the on-board models: the labelled thermal frames (``thermal_frames``) and the human
classifier's fit and export (``human_classifier``).

May import: ``runs`` and below; ``controllers``.
"""
