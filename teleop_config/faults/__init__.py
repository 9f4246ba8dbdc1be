"""The fault entries of ``CellConfig.impairments``: network impairments (``models``),
process faults (``process``), e-stop presses (``estop_entry``), told apart by ``kind``
(``impairment``); their timing fields (``timing``). Carried out by :mod:`services.faults`
(docs/faults.md). Re-exports nothing."""
