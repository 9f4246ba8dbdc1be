"""services: the processes (master, slave, hardware, recorder, ...) and the ``teleop`` CLI."""
