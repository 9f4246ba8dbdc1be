"""Scripted fault and latency injection (docs/faults.md).

* Network impairments of one stream at its receiver(s) — delay, jitter, loss, bursty loss
  (Gilbert-Elliott), duplication, reordering, bit corruption, blackout, delivery stall,
  rate limit — run inside the receiving service as the ``channel`` of its inbox
  (:func:`~services.faults.channel.build_channel`, called by
  ``services.procs.channels.channel_for``).
* Process faults — kill, freeze, restart — start inside the faulted service at an exact
  tick and are completed by the orchestrator's ``control`` hook
  (:func:`~services.faults.process.fault_control`).
* The emergency stop — pressed and cleared at exact ticks
  (:class:`~teleop_config.faults.estop_entry.EStopEntry`), acted on by both hardware services as
  they act on ``teleop estop``.

Both kinds are entries of ``CellConfig.impairments``
(:data:`teleop_config.faults.impairment.Impairment`, told apart by ``kind``). In lockstep every
decision is a pure function of (seed, stream, message tick).

The configuration imports only the model modules (``impairment``, ``models``, ``process``,
``estop_entry``, ``timing``), which import nothing of ``services`` but
:mod:`teleop_config.names`; this package re-exports nothing, so importing one of them loads no
channel or plan code (docs/architecture.md, "Layers").
"""
