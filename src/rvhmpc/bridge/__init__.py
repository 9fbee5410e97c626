"""PX4 offboard bridge over MAVLink, its safety supervisor, the flight log and a loopback PX4 stand-in.

Layer 8 of ``docs/architecture.md``. Importing this package imports nothing optional: pymavlink
(``pip install "rvhmpc[fly]"``) is imported only when a MAVLink link is opened, RotorPy only when a
stand-in is built.

The bridge (``rvhmpc fly``, :func:`rvhmpc.bridge.runner.run_fly`):
:mod:`~rvhmpc.bridge.fly` (the flight sequence), :mod:`~rvhmpc.bridge.pilot` (the controller adapter),
:mod:`~rvhmpc.bridge.supervisor` (the safety rules), :mod:`~rvhmpc.bridge.abort` (the abort procedure),
:mod:`~rvhmpc.bridge.setpoint` (thrust and rates to PX4's setpoint), :mod:`~rvhmpc.bridge.clock`
(real-time and lockstep loops), :mod:`~rvhmpc.bridge.flightlog`, :mod:`~rvhmpc.bridge.outcome`.

MAVLink and PX4: :mod:`~rvhmpc.bridge.link` (transport), :mod:`~rvhmpc.bridge.telemetry` (decoding),
:mod:`~rvhmpc.bridge.handshake`, :mod:`~rvhmpc.bridge.commands` (COMMAND_LONG with ACK and retries),
:mod:`~rvhmpc.bridge.sources` (deck pose), :mod:`~rvhmpc.bridge.frames` (NED/FRD <-> ENU/FLU),
:mod:`~rvhmpc.bridge.px4` (custom modes), :mod:`~rvhmpc.bridge.settings` (``[bridge]``,
``[supervisor]``, ``[standin]``).

The loopback vehicle (``rvhmpc vehicle``, :func:`rvhmpc.bridge.runner.run_vehicle`):
:mod:`~rvhmpc.bridge.standin`, :mod:`~rvhmpc.bridge.standin_setup` (deck, faults),
:mod:`~rvhmpc.bridge.px4_emulation` (PX4's mode rules and position hold).
"""
