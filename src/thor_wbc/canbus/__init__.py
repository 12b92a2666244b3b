"""Emulated CAN protocol between the whole-body controller host and the dual-axis drives.

- :mod:`~thor_wbc.canbus.protocol`: arbitration IDs, payload layouts, fixed-point
  scaling, encode/decode to :class:`can.Message`.
- :mod:`~thor_wbc.canbus.layout`: which joints each dual-axis drive serves, on which bus.
- :mod:`~thor_wbc.canbus.timing`: exact classic-CAN frame lengths, bus load, and an
  arbitration scheduler reporting per-frame latency.
- :mod:`~thor_wbc.canbus.host`: whole-body joint arrays ↔ frames on python-can buses.
- :mod:`~thor_wbc.canbus.drive_endpoint`: the drive side a simulator runs (setpoints into
  a :class:`~thor_wbc.drives.bank.DriveBank`, feedback, heartbeats, timeouts, faults).
- :mod:`~thor_wbc.canbus.parameters`: what each ``can`` parameter means (unit, range).

The frame table is documented in ``docs/can_protocol.md``.
"""
