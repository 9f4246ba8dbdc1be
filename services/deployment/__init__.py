"""Distributed deployment helpers: configs of routers and clients, process launching,
telemetry collection, several cells through one router.

Modules: :mod:`~services.deployment.topology` (configs), :mod:`~services.deployment.launch`
(processes), :mod:`~services.deployment.collect` (records from telemetry),
:mod:`~services.deployment.cells` (many cells, one router; its benchmark is
``teleop bench --only cells``). The namespaced test hosts and the two-site layout on them
are test code: tests/support/netns.py, tests/support/twosites.py. See docs/deployment.md.
"""
