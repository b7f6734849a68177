#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""lfslam-eval against evo (PyPI, pinned in tools/setup-evo) on the same TUM files.

Makes realistic estimate / ground truth pairs: the simulator's preset A ground truth
(test/data/evaluation/, written by `lfslam-sim simulate --preset A --snapshots 200`) and a
longer analytic 3-D path, each with an estimate that has noise, drift, jittered and missing
stamps, a rigid offset or a scale; runs evo_ape (-a, -a -s, none) and evo_rpe (--delta 1
--delta_unit m; trans_part, angle_deg, rot_part) and checks lfslam-eval's figures agree
(relative 1e-6 or absolute 1e-9). Also checks lfslam-eval's user errors (exit 2).

Exit status: 0 pass, 1 fail, 77 skip (the evo venv cannot be built: PyPI cannot be reached).
Usage: test_evaluation_evo.py LFSLAM_EVAL_BINARY TEST_DATA_DIR
"""
import ast
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MAX_DIFF = 0.02  # passed to both: evo's own default is 0.01
REL_TOL, ABS_TOL = 1e-6, 1e-9
STATS = ("rmse", "mean", "median", "std", "min", "max")

failures = []


def check(condition, message):
    if not condition:
        failures.append(message)
        print("FAIL:", message)


# --- Quaternions (w, x, y, z) and rotations, enough for the trajectories. ---
def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def qaxis(axis, angle):
    n = math.sqrt(sum(c * c for c in axis)) or 1.0
    s = math.sin(angle / 2) / n
    return (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)


def qrotate(q, v):
    w, x, y, z = qmul(qmul(q, (0.0, *v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def qnoise(rng, sigma_rad):
    return qaxis((rng.gauss(0, 1), rng.gauss(0, 1), rng.gauss(0, 1)), rng.gauss(0, sigma_rad))


def write_tum(path, poses):
    with open(path, "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for t, p, q in poses:
            f.write("%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n" %
                    (t, p[0], p[1], p[2], q[1], q[2], q[3], q[0]))


def read_tum(path):
    poses = []
    for line in open(path):
        line = line.split("#")[0].split()
        if line:
            v = [float(x) for x in line]
            poses.append((v[0], tuple(v[1:4]), (v[7], v[4], v[5], v[6])))
    return poses


def perturb(rng, gt, *, scale=1.0, rigid=None, drift_m=0.003, noise_m=0.01, noise_deg=0.3,
            yaw_drift_deg_per_m=0.2, jitter_s=0.004, drop_every=13):
    """An estimate of `gt`: random-walk drift plus white noise in position, noise and yaw drift
    in orientation, jittered stamps, missing poses, then a scale and a rigid transform."""
    out, walk, walked, previous = [], [0.0, 0.0, 0.0], 0.0, None
    rotation, translation = rigid or ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for i, (t, p, q) in enumerate(gt):
        if previous is not None:
            walked += math.dist(p, previous)
        previous = p
        walk = [w + rng.gauss(0, drift_m) for w in walk]
        if drop_every and i % drop_every == drop_every // 2:
            continue
        pos = [scale * (p[k] + walk[k] + rng.gauss(0, noise_m)) for k in range(3)]
        pos = [c + d for c, d in zip(qrotate(rotation, pos), translation)]
        drift = qaxis((0, 0, 1), math.radians(yaw_drift_deg_per_m * walked))
        ori = qmul(rotation, qmul(qmul(drift, q), qnoise(rng, math.radians(noise_deg))))
        out.append((t + rng.uniform(-jitter_s, jitter_s), tuple(pos), ori))
    return out


def analytic(t):
    """A 3-D path (a drone's figure eight with climbs), orientation along the motion."""
    p = (12 * math.sin(0.11 * t), 7 * math.sin(0.22 * t), 1.5 + 0.8 * math.sin(0.07 * t))
    yaw = math.atan2(1.54 * math.cos(0.22 * t), 1.32 * math.cos(0.11 * t))
    q = qmul(qaxis((0, 0, 1), yaw), qaxis((1, 0, 0), 0.1 * math.sin(0.5 * t)))
    return p, q


def evo(venv, tool, args, workdir, name):
    result = os.path.join(workdir, name + ".zip")
    env = dict(os.environ, HOME=workdir, MPLBACKEND="Agg")
    cmd = [os.path.join(venv, "bin", tool), "tum", *args, "--t_max_diff", str(MAX_DIFF),
           "--save_results", result, "--no_warnings"]
    run = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if run.returncode != 0:
        raise RuntimeError("%s failed (%d):\n%s%s" % (" ".join(cmd), run.returncode, run.stdout,
                                                         run.stderr))
    with zipfile.ZipFile(result) as z:
        stats = json.loads(z.read("stats.json"))
        # The count from the error array's .npy header ({'shape': (N,), ...}).
        header = z.read("error_array.npy")[:256].decode("latin1")
        shape = ast.literal_eval(header[header.index("{"):header.index("}") + 1])["shape"]
        stats["count"] = shape[0]
    return stats


def ours(binary, gt, est, align, workdir, name):
    out = os.path.join(workdir, name + ".json")
    run = subprocess.run([binary, "--gt", gt, "--est", est, "--align", align, "--max-diff",
                          str(MAX_DIFF), "--delta", "1", "--json", out],
                         capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError("lfslam-eval failed (%d): %s" % (run.returncode, run.stderr))
    return json.load(open(out))


def compare(case, what, mine, theirs, table):
    check(mine["count"] == theirs["count"],
          "%s %s: count %d, evo %d" % (case, what, mine["count"], theirs["count"]))
    worst = 0.0
    for key in STATS:
        a, b = mine[key], theirs[key]
        diff = abs(a - b)
        worst = max(worst, diff / abs(b) if b else diff)
        check(diff <= max(ABS_TOL, REL_TOL * abs(b)),
              "%s %s %s: ours %.17g, evo %.17g" % (case, what, key, a, b))
    table.append("  %-22s %-18s n=%4d rmse %.9g (evo %.9g)  worst rel. diff %.1e" %
                 (case, what, mine["count"], mine["rmse"], theirs["rmse"], worst))


def user_errors(binary, workdir, gt):
    bad = os.path.join(workdir, "bad.txt")
    with open(bad, "w") as f:
        f.write("# ok\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n")
    cases = [
        ([], "--gt is required"),
        (["--gt", gt, "--est", os.path.join(workdir, "missing.txt")],
         "missing.txt: cannot open for reading"),
        (["--gt", gt, "--est", bad], "bad.txt:3: expected 8 fields"),
        (["--gt", gt, "--est", gt, "--align", "affine"], "--align: expected none, se3 or sim3, got 'affine'"),
        (["--gt", gt, "--est", gt, "--max-diff", "-1"], "--max-diff: expected a number > 0, got '-1'"),
        (["--gt", gt, "--est", gt, "--plot", os.path.join(workdir, "no", "dir.png")],
         "cannot write the plot"),
    ]
    for args, message in cases:
        run = subprocess.run([binary, *args], capture_output=True, text=True)
        check(run.returncode == 2 and message in run.stderr,
              "lfslam-eval %s: exit %d, stderr %r (want 2 and %r)" %
              (" ".join(args), run.returncode, run.stderr, message))


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    binary, data = sys.argv[1], sys.argv[2]
    sim_gt = os.path.join(data, "sim_preset_A_groundtruth.txt")
    with tempfile.TemporaryDirectory(prefix="lfslam_eval_evo.") as work:
        user_errors(binary, work, sim_gt)
        setup = subprocess.run([os.path.join(REPO, "tools", "setup-evo")])
        if setup.returncode == 77:
            print("SKIP: no evo venv (PyPI cannot be reached)")
            return 77
        if setup.returncode != 0:
            print("FAIL: tools/setup-evo exited with %d" % setup.returncode)
            return 1
        venv = os.path.join(REPO, ".cache", "evo-venv")

        rng = random.Random(20261213)
        rigid = (qmul(qaxis((0, 0, 1), 0.6), qaxis((1, 1, 0), 0.05)), (2.0, -3.0, 0.4))
        gt_a = read_tum(sim_gt)
        gt_long = [(1000 + j / 20, *analytic(j / 20)) for j in range(2400)]  # 120 s, 20 Hz
        est_long = [(1000 + k / 30, *analytic(k / 30)) for k in range(3600)]  # 30 Hz
        files = {}

        def put(name, poses):
            files[name] = os.path.join(work, name + ".txt")
            write_tum(files[name], poses)
        put("gt_a", gt_a)
        put("est_a", perturb(rng, gt_a, rigid=rigid))
        put("est_a_scaled", perturb(rng, gt_a, rigid=rigid, scale=0.6))
        put("gt_long", gt_long)
        put("est_long", perturb(rng, est_long, rigid=rigid, drift_m=0.005, noise_m=0.02,
                                drop_every=0))
        put("est_long_scaled", perturb(rng, est_long, rigid=rigid, scale=2.5, drop_every=17))

        cases = [  # name, gt, est, our --align, evo's alignment flags
            ("simA se3", "gt_a", "est_a", "se3", ["-a"]),
            ("simA none", "gt_a", "est_a", "none", []),
            ("simA-scaled sim3", "gt_a", "est_a_scaled", "sim3", ["-a", "-s"]),
            ("long se3", "gt_long", "est_long", "se3", ["-a"]),
            ("long-scaled sim3", "gt_long", "est_long_scaled", "sim3", ["-a", "-s"]),
        ]
        table = []
        for n, (case, gt, est, align, flags) in enumerate(cases):
            pair = [files[gt], files[est]]
            mine = ours(binary, *pair, align, work, "ours%d" % n)
            compare(case, "ATE (m)", mine["ate_m"],
                    evo(venv, "evo_ape", [*pair, *flags], work, "ape%d" % n), table)
            if not flags:
                continue  # RPE does not depend on a rigid alignment; the se3 cases cover it
            for relation, key in (("trans_part", "translation_m"), ("angle_deg", "rotation_deg"),
                                  ("rot_part", "rotation_part")):
                theirs = evo(venv, "evo_rpe", [*pair, *flags, "--delta", "1", "--delta_unit",
                                               "m", "-r", relation], work,
                             "rpe%d_%s" % (n, relation))
                compare(case, "RPE " + relation, mine["rpe"][key], theirs, table)
            check(mine["matched"] > 0.8 * min(len(read_tum(files[gt])),
                                              len(read_tum(files[est]))),
                  "%s: only %d poses associated" % (case, mine["matched"]))

        # The plot is a PNG.
        png = os.path.join(work, "plot.png")
        run = subprocess.run([binary, "--gt", files["gt_a"], "--est", files["est_a"], "--plot",
                              png], capture_output=True, text=True)
        check(run.returncode == 0 and open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n",
              "lfslam-eval --plot: exit %d, %s" % (run.returncode, run.stderr))

        print("lfslam-eval against evo (stats rmse/mean/median/std/min/max, tolerance rel. %g "
              "or abs. %g):" % (REL_TOL, ABS_TOL))
        print("\n".join(table))
    if failures:
        print("%d failure(s)" % len(failures))
        return 1
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
