"""Running a scenario: the simulation loop (``simulation``), building the backpacks
(``backpacks``), a scenario run and its outputs (``scenario_run``), the human search run
(``search_run``), output folders, locks and writers (``outputs``) and signal handling
(``interrupts``).

May import: ``analysis`` and below; ``controllers``.
"""
