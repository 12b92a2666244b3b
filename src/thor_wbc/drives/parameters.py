"""Description, unit and range of every ``drives`` parameter (``params/drives.yaml``).

The SEA, nominal-plant and force-loop constants are documented on their dataclass fields
(:class:`~thor_wbc.drives.sea.SeaSpec`, :class:`~thor_wbc.drives.force_control.NominalPlant`,
:class:`~thor_wbc.drives.force_control.ForceGains`); the values :class:`~thor_wbc.drives.bank.DriveBank`
and the identification benchmark read from the dict itself are documented here.
"""
from __future__ import annotations

from thor_wbc.drives.force_control import ForceGains, NominalPlant
from thor_wbc.drives.sea import SeaSpec
from thor_wbc.params import ParamDoc, field_docs

_LOOKUP = "looked up by the joint name without l_/r_, whole (hip_yaw) then its first word (shoulder)"

PARAM_DOCS: dict[str, ParamDoc] = {
    "rate_hz": ParamDoc("drive loop rate (Sec. 5.1: 2 kHz); its period must equal the physics step", "Hz", gt=0),
    "model": ParamDoc("sea: SEA plants with their force loops (legs) and stiff velocity-controlled drives (upper "
                      "body); ideal: τ = sat(τ*_a)", "enum: sea|ideal"),
    "seed": ParamDoc("seed of the force-sensor noise", "-"),
    **field_docs(SeaSpec, "sea."),
    "sysid.duration_s": ParamDoc("length of the fixed-fixture identification run (scripts/bench.py drive)", "s",
                                 gt=0),
    "sysid.rms_current_A": ParamDoc("RMS of the identification's band-limited noise current", "A", ge=0),
    "sysid.bias_current_A": ParamDoc("bias of the identification current, preloading the spring", "A"),
    "sysid.band_hz": ParamDoc("[low, high] band of the noise (4th-order Butterworth band-pass)", "Hz", gt=0),
    "sysid.seed": ParamDoc("seed of the excitation and of the sensor noise", "-"),
    **field_docs(NominalPlant, "nominal_plant."),
    **field_docs(ForceGains, "force_control."),
    "force_control.dob.enabled": ParamDoc("disturbance observer (DOB) of Fig. 5 in the force loop", "bool"),
    "impedance.mode": ParamDoc("actuator_damping: Eq. (27), damping b_ℓ on the actuator velocity; joint_damping: "
                               "Eq. (26), damping b_q on the joint velocity", "enum: actuator_damping|joint_damping"),
    "impedance.k_q_Nmprad": ParamDoc("joint stiffness k_q of Eqs. (26)-(27) toward q*_a (paper: 0, position "
                                     "feedback off during locomotion)", "N m/rad", ge=0),
    "impedance.b_q_Nmsprad": ParamDoc("joint damping b_q of Eq. (26) (joint_damping mode)", "N m s/rad", ge=0),
    "impedance.b_l_Nspm": ParamDoc("actuator damping b_ℓ of Eq. (27) (paper: 10000 N s/m)", "N s/m", ge=0),
    "impedance.eta": ParamDoc("η of Eqs. (26)-(27): biases the velocity setpoint towards zero (paper: 0.625)", "-",
                              ge=0, le=1),
    "mechanisms.*.axes": ParamDoc("joint axes e₀, e₁ of this left-leg universal joint, R(q) = Rot(e₀, q₀) "
                                  "Rot(e₁, q₁); 2 × 3, row-major (the right leg mirrors y)", "-"),
    "mechanisms.*.moving_points_m": ParamDoc("attachment points p_i of its two SEAs on the child link, joint frame "
                                             "at q = 0; 2 × 3, row-major (the right leg mirrors y)", "m"),
    "mechanisms.*.base_points_m": ParamDoc("attachment points a_i of its two SEAs on the parent link, joint frame; "
                                           "2 × 3, row-major (the right leg mirrors y)", "m"),
    "mechanisms.hip_pitch_moment_arm_m": ParamDoc("constant effective moment arm r of the hip pitch Hoeken linkage: "
                                                  "ℓ = r q", "m", gt=0),
    "mechanisms.knee_pitch_moment_arm_m": ParamDoc("constant effective moment arm r of the knee pitch Hoeken "
                                                   "linkage", "m", gt=0),
    "torque_limits_Nm.*": ParamDoc(f"joint torque limit τ_max of the drives, {_LOOKUP}: setpoints and torques "
                                   "are clipped to ±τ_max", "N m", gt=0),
    "velocity_gains_Nmsprad.*": ParamDoc(f"velocity gain K_v of the stiff upper-body drives, τ = sat(τ*_a + K_v "
                                         f"(q̇*_a − q̇)), {_LOOKUP}", "N m s/rad", ge=0),
    "safe_damping_Nmsprad.*": ParamDoc(f"safe damping b of the damping and fault modes, τ* = −b q̇, {_LOOKUP}",
                                       "N m s/rad", ge=0),
}
"""The parameters of group ``drives`` (relative names), read by :class:`~thor_wbc.drives.bank.DriveBank`
(``sysid``: by the identification benchmark)."""
