"""Distributed deployment helpers: configs of routers and clients, process launching, test
hosts in network namespaces, telemetry collection, several cells through one router.

Modules: :mod:`~services.deploy.topology` (configs), :mod:`~services.deploy.launch`
(processes), :mod:`~services.deploy.collect` (records from telemetry),
:mod:`~services.deploy.netns` (namespaced test hosts), :mod:`~services.deploy.twosites`
(two sites and a router host), :mod:`~services.deploy.cells` (many cells, one router; its
benchmark is ``teleop bench --only cells``). See docs/deployment.md.
"""
