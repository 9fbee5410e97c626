"""PX4 offboard bridge over MAVLink, its safety supervisor, the flight log and a loopback PX4 stand-in.

Layer 8 of ``docs/architecture.md``: it flies :class:`rvhmpc.mission.LandingPilot` (the pilot ``rvhmpc
land`` flies) and is configured by the project's :class:`~rvhmpc.config.Config` (``[bridge]``,
``[supervisor]``, ``[standin]``). Importing this package imports nothing optional: pymavlink (``pip
install "rvhmpc[fly]"``) is imported only when a MAVLink link is opened, RotorPy only when a stand-in is
built.

The bridge (``rvhmpc fly``, :func:`rvhmpc.bridge.runner.run_fly`):
:mod:`~rvhmpc.bridge.fly` (the flight sequence), :mod:`~rvhmpc.bridge.takeover` (stream lead, OFFBOARD
with retries, arming), :mod:`~rvhmpc.bridge.params` (PX4 parameters checked before taking control),
:mod:`~rvhmpc.bridge.supervisor` (the safety rules),
:mod:`~rvhmpc.bridge.abort` (the abort procedure), :mod:`~rvhmpc.bridge.setpoint` (thrust and rates to
PX4's setpoint), :mod:`~rvhmpc.bridge.touchdown` (the bridge's touchdown estimate),
:mod:`~rvhmpc.bridge.clock` (real-time and lockstep loops), :mod:`~rvhmpc.bridge.flightlog` and
:mod:`~rvhmpc.bridge.events` (the flight log), :mod:`~rvhmpc.bridge.outcome`, and
:mod:`~rvhmpc.bridge.replay` (a flight log read back as a ``LandingResult``, for ``rvhmpc report``).

MAVLink and PX4: :mod:`~rvhmpc.bridge.link` (transport), :mod:`~rvhmpc.bridge.telemetry` (decoding),
:mod:`~rvhmpc.bridge.handshake`, :mod:`~rvhmpc.bridge.commands` (COMMAND_LONG with ACK and retries),
:mod:`~rvhmpc.bridge.sources` (deck pose), :mod:`~rvhmpc.bridge.frames` (NED/FRD <-> ENU/FLU),
:mod:`~rvhmpc.bridge.px4` (custom modes).

The loopback vehicle (``rvhmpc vehicle``, :func:`rvhmpc.bridge.runner.run_vehicle`):
:mod:`~rvhmpc.bridge.standin`, :mod:`~rvhmpc.bridge.standin_setup` (its world, deck output, faults),
:mod:`~rvhmpc.bridge.px4_emulation` (PX4's mode rules, position hold, attitude loop and parameters);
:mod:`~rvhmpc.bridge.kill_table` (``python -m rvhmpc.bridge.kill_table``: the bridge killed mid-descent,
docs/results/bridge-kill).
"""
