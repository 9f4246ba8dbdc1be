"""A cell's configuration: the models of every section, their bounds, and loading a file.

A leaf of the project: it imports ``teleop_core``, ``sim_hw`` and ``teleop_records`` for
their sections' models, and nothing of ``services`` or ``dashboards``, so that both (and the
processes, the CLI and the read-back of a recording) use one configuration without importing
each other (docs/architecture.md, "Layers"). This package re-exports nothing: importing
:mod:`teleop_config.names` loads no model.

* :mod:`~teleop_config.cell`: ``CellConfig`` and ``load_config`` (file, overrides, environment)
* :mod:`~teleop_config.bounds`: the sanity bounds every numeric field is checked against
* :mod:`~teleop_config.toml`: a configuration written back as TOML
* :mod:`~teleop_config.names`: the services' names and the rule for key-expression names
* :mod:`~teleop_config.sites`: the two sites' routers (``teleop up --site``)
* :mod:`~teleop_config.transport`: ``ZenohConfig``, the topology part, and its ``zenoh.Config``
* :mod:`~teleop_config.faults`: the impairments, process faults and e-stop entries of a
  scenario (carried out by :mod:`services.faults`)
"""
