"""Description, unit and range of every ``can`` parameter (``params/drives.yaml``).

The fixed-point resolutions are documented on :class:`~thor_wbc.canbus.protocol.Scaling`; the
rates, timeouts and the drive table, read from the dict by the drive endpoint, the simulator's
CAN path and the bus benchmark, are documented here.
"""
from __future__ import annotations

from thor_wbc.canbus.protocol import MAX_NODE, Scaling
from thor_wbc.params import ParamDoc, field_docs

PARAM_DOCS: dict[str, ParamDoc] = {
    "bitrate_bps": ParamDoc("bit rate of each bus (classic CAN 2.0A, 11-bit identifiers): the bus load reported "
                            "in the drive diagnostics and the timing of scripts/bench.py can", "bit/s", gt=0),
    "control_rate_hz": ParamDoc("host setpoint rate, one setpoint frame per drive per period; the simulator sends "
                                "them every sim_bridge control period (the runner keeps the two equal)", "Hz", gt=0),
    "torque_feedback_divider": ParamDoc("a drive sends FEEDBACK_TORQUE with every this-many-th setpoint (its state "
                                        "with every one)", "-", ge=1),
    "heartbeat_hz": ParamDoc("host and drive heartbeat rate", "Hz", gt=0),
    "command_timeout_s": ParamDoc("a drive without a setpoint for this long goes to safe damping and sends a fault "
                                  "frame", "s", gt=0),
    "heartbeat_timeout_s": ParamDoc("a drive without a host heartbeat for this long goes to safe damping and sends "
                                    "a fault frame", "s", gt=0),
    "drive_response_delay_s": ParamDoc("drive processing time before its feedback frames (scripts/bench.py can)",
                                       "s", ge=0),
    **field_docs(Scaling, "scaling."),
    "drives.*.node": ParamDoc(f"CAN node id of this dual-axis drive (1..{MAX_NODE}, lower = higher priority)", "-",
                              ge=1, le=MAX_NODE),
    "drives.*.bus": ParamDoc("index of the bus it is on", "-", ge=0),
    "drives.*.axes": ParamDoc("the joints of its two axes (\"\" = unused axis)", "joint names"),
    "drives.*.limp_on_loss": ParamDoc("the robot stands without this drive: when it falls silent or faults, the "
                                      "simulator's host puts it alone in damping (its joints limp) and runs on "
                                      "(degraded), instead of safe damping for every drive", "bool"),
}
"""The parameters of group ``can`` (relative names)."""
