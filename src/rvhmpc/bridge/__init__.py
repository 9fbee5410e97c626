"""PX4 offboard bridge over MAVLink, its safety supervisor, the flight log and a loopback PX4 stand-in.

Layer 8 of ``docs/architecture.md``. Importing this package imports nothing optional: pymavlink
(``pip install "rvhmpc[fly]"``) is imported only when a MAVLink link is opened.

Modules: :mod:`~rvhmpc.bridge.frames` (NED/FRD <-> ENU/FLU), :mod:`~rvhmpc.bridge.px4` (PX4 modes),
:mod:`~rvhmpc.bridge.settings`, :mod:`~rvhmpc.bridge.supervisor`, :mod:`~rvhmpc.bridge.flightlog`,
:mod:`~rvhmpc.bridge.pilot` (the controller adapter), :mod:`~rvhmpc.bridge.link`,
:mod:`~rvhmpc.bridge.sources` (deck pose), :mod:`~rvhmpc.bridge.clock`, :mod:`~rvhmpc.bridge.fly`
(the bridge) and :mod:`~rvhmpc.bridge.standin` (the loopback vehicle).
"""
