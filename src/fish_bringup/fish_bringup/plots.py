"""The mission figure: depth, heading and joint angles against time, targets dashed.

One figure for every source: a headless run's :class:`~fish_bringup.headless.Trajectory`, or
a recording converted by :func:`fish_bringup.mission_bag.trajectory_from_bag`.
"""

import math

import numpy as np

from fish_bringup.headless import JOINT_NAMES


def plot_trajectory(trajectory, path, title=None):
    """Write the mission figure of a trajectory to a PNG file.

    Parameters
    ----------
    trajectory : fish_bringup.headless.Trajectory
        Time series; ``extra`` may hold ``depth_setpoint`` (m, positive down),
        ``heading_setpoint`` (rad, ENU yaw), ``fin_angle`` and ``tail_bias`` (rad).
    path : str or pathlib.Path
        Output PNG.
    title : str, optional
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trajectory.t
    extra = trajectory.extra
    figure, (ax_depth, ax_heading, ax_joints) = plt.subplots(
        3, 1, sharex=True, figsize=(9, 9), constrained_layout=True
    )
    ax_depth.plot(t, 100 * trajectory.depth, color="C0", label="depth")
    if "depth_setpoint" in extra:
        ax_depth.plot(t, 100 * np.asarray(extra["depth_setpoint"]), "k--", label="target")
    ax_depth.invert_yaxis()
    ax_depth.set_ylabel("depth below surface (cm)")
    if "fin_angle" in extra:
        fin = ax_depth.twinx()
        fin.plot(t, np.degrees(np.asarray(extra["fin_angle"])), color="C3", alpha=0.6,
                 label="fin angle")
        fin.set_ylabel("pectoral fin angle (deg)", color="C3")
    ax_depth.legend(loc="upper right")

    ax_heading.plot(t, np.degrees(trajectory.rpy[:, 2]), color="C0", label="yaw")
    if "heading_setpoint" in extra:
        target = np.asarray(extra["heading_setpoint"], dtype=float)
        # Draw the target on the branch of the unwrapped yaw.
        target = target + 2 * math.pi * np.round((trajectory.rpy[:, 2] - target) / (2 * math.pi))
        ax_heading.plot(t, np.degrees(target), "k--", label="target")
    ax_heading.plot(t, np.degrees(trajectory.rpy[:, 1]), color="C1", alpha=0.7, label="pitch")
    ax_heading.plot(t, np.degrees(trajectory.rpy[:, 0]), color="C2", alpha=0.7, label="roll")
    ax_heading.set_ylabel("attitude (deg), yaw ENU")
    ax_heading.legend(loc="upper right")

    for i, name in enumerate(JOINT_NAMES):
        ax_joints.plot(t, np.degrees(trajectory.joints[:, i]), color=f"C{i}", label=name)
        ax_joints.plot(t, np.degrees(trajectory.command[:, i]), "--", color=f"C{i}",
                       linewidth=0.8)
    ax_joints.set_ylabel("joint angle (deg); commanded dashed")
    ax_joints.set_xlabel("time (s)")
    ax_joints.legend(loc="upper right", ncol=4, fontsize="small")
    if title:
        figure.suptitle(title)
    figure.savefig(path, dpi=110)
    plt.close(figure)
