"""Scenarios: the TOML schema and loading (``loader``) and the placement checks (``placement``).

May import: ``sensors``, ``worlds``, ``body`` and below.
"""
