"""Studies: protocols that run the simulator and write summaries and plots, each module
exporting its record (``record.Study``: name, help, options, how it runs), listed in
``registry``; the study runner (``runner``) that runs their trials on Dask.

May import: ``training``, ``runs`` and everything below.
"""
