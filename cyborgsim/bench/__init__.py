"""Benchmarks (``python -m cyborgsim bench``): the physics and backpack loop (``loop``) and the
thermal camera and blob detector (``thermal``).

May import: everything below the CLI.
"""
