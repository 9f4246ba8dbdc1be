"""Distributed deployment helpers: configs of routers and clients, process launching,
telemetry collection, several cells through one router.

Modules: :mod:`~services.deploy.topology` (configs), :mod:`~services.deploy.launch`
(processes), :mod:`~services.deploy.collect` (records from telemetry),
:mod:`~services.deploy.cells` (many cells, one router; its benchmark is
``teleop bench --only cells``). The namespaced test hosts and the two-site layout on them
are test code: tests/support/netns.py, tests/support/twosites.py. See docs/deployment.md.
"""
