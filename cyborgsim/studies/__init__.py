"""Studies: protocols that run the simulator and write summaries and plots; the study runner
(``runner``) that runs their trials on Dask.

May import: ``training``, ``runs`` and everything below.
"""
