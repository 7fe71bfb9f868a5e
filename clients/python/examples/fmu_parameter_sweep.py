"""Sweep the hinge offset l1 of HawkmothClosedLoop.fmu (Table 4.6's trade study, closed loop): the wing-beat
ripple of the pitch rate q shrinks as the hinge moves toward the centre of gravity, to about half at a
quarter of the nominal offset, and grows a little again with the hinge on it (16.4, 13.6, 10.9, 9.0 and
9.2 rad/s peak to peak), while the 0.2 m/s climb command is followed at every offset.

    cargo xtask fmu
    python clients/python/examples/fmu_parameter_sweep.py
"""
import numpy as np
from fmpy import simulate_fmu

nominal = 0.2846 * 42.1e-3
for frac in [1.0, 0.75, 0.5, 0.25, 0.0]:
    r = simulate_fmu("target/fmu/fmi2/HawkmothClosedLoop.fmu", stop_time=2.0, output_interval=1 / 3000,
                     start_values={"hinge_offset": frac * nominal, "u_ref": 0.2}, output=["u", "q"])
    last = r[-300:]
    print(f"l1 = {frac:4.2f} x nominal: u = {np.mean(last['u']):.3f} m/s, q ripple = {np.ptp(last['q']):.2f} rad/s peak to peak")
