"""Drive-side models of the low-level controller (Sec. 5.1), run at 2 kHz by a simulator.

- :mod:`~thor_wbc.drives.filters`: Eq. (23) notch, low-pass, Eq. (24) leaky integrator.
- :mod:`~thor_wbc.drives.sea`: linear SEA plant of Eq. (25), coupled to the joint motion.
- :mod:`~thor_wbc.drives.force_control`: PID + feed-forward + DOB force loop (Fig. 5).
- :mod:`~thor_wbc.drives.sysid`: H1 identification of the Eq. (25) model.
- :mod:`~thor_wbc.drives.mechanisms`: ℓ(q), J_ℓ(q), inverse statics (Eqs. (26)-(27)).
- :mod:`~thor_wbc.drives.bank`: :class:`DriveBank`, all 30 joint drives behind one step().
- :mod:`~thor_wbc.drives.parameters`: what each ``drives`` parameter means (unit, range).

See ``docs/drives.md``.
"""
