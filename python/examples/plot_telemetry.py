"""Runs one closed-loop cycle and plots its telemetry with matplotlib: the right leg's joint
tracking, the commanded motor currents, and the balance (planned and
actual GCoM, the balance point the controller used).

    python examples/plot_telemetry.py [--scenario ideal] [--seconds 30] [--out telemetry.png]
"""

import argparse

import matplotlib

matplotlib.use("Agg")  # files, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import aaubot  # noqa: E402

JOINTS = ["j03_right_ankle_pitch", "j04_right_knee_pitch", "j05_right_hip_pitch",
          "j02_right_ankle_roll"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="ideal")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="telemetry.png")
    a = ap.parse_args()
    config = aaubot.Config().set("scenario", a.scenario)
    r = aaubot.run(config, seconds=a.seconds, seed=a.seed)
    tel = r["telemetry"]
    t = tel["t_s"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), sharex=True)
    ax = axes[0]
    for j in JOINTS:
        (line,) = ax.plot(t, np.degrees(tel[f"{j}_ref_rad"]), "--", lw=1)
        ax.plot(t, np.degrees(tel[f"{j}_rad"]), color=line.get_color(), lw=1.2,
                label=j.split("_", 1)[1].replace("_", " "))
    ax.set_ylabel("angle [deg]")
    ax.set_title(f"{a.scenario}, seed {a.seed}, 250 Hz: reference (dashed) and actual")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[1]
    for j in JOINTS:
        ax.plot(t, tel[f"{j}_current_a"], lw=0.8, label=j.split("_", 1)[1].replace("_", " "))
    ax.set_ylabel("motor current [A]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("commanded motor currents (the controller limits them at 2 i_N, Eq. 6.17)")
    ax = axes[2]
    ax.plot(t, tel["gcom_ref_y_m"] * 1e3, "--", label="planned GCoM y")
    ax.plot(t, tel["gcom_y_m"] * 1e3, label="actual GCoM y")
    ax.plot(t, tel["zmp_est_y_m"] * 1e3, lw=0.7, label="balance point y (controller)")
    ax.set_ylabel("y [mm]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper right", fontsize=8)
    status = "completed" if r["completed"] else f"fell: {r['fall_reason']}"
    ax.set_title(f"balance ({status}; max tracking error {r['max_tracking_error_deg_all']:.2f} deg)")
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"{a.out}: {len(t)} samples, state hash {r['state_hash']}")


if __name__ == "__main__":
    main()
