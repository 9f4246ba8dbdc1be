"""``python -m services.scenario run|list|show ...`` (the same as ``teleop scenario``)."""

from services.scenario.cli import scenario_app

scenario_app(prog_name="python -m services.scenario")
