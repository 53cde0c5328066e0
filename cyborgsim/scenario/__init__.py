"""Scenarios: the schema and the typed scenario (``spec``), loading and checking a file or a
study's table (``loader``) and the placement checks (``placement``).

May import: ``sensors``, ``worlds``, ``body`` and below, and the backpack's parameter types
(``controllers``).
"""
