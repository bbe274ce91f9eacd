"""The paper's scenario from Python: tube MPC flies the quadrotor past the wall under wind and
draws Fig. 4 (docs/python.md).   python3 examples/python/quadrotor.py [RUNS] [PNG]"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import tubempc

runs = int(sys.argv[1]) if len(sys.argv) > 1 else 50
res = tubempc.run(controller="tube", runs=runs, record_runs=runs)  # the embedded default
s, tube, wall = res["summary"]["tube"], res["tube"], tubempc.config()["model"]["wall"]
print("tube MPC: %d of %d runs crossed the wall, %d tube exits, max p_x %.3f m"
      % (s["violating_runs"], runs, s["tube_exits"], max(r["x"][:, 0].max() for r in tube["runs"])))
ax = plt.figure(figsize=(8, 6)).add_subplot(projection="3d")
for r in tube["runs"]:  # p_x and p_z of every disturbed closed loop
    ax.plot(r["t"], r["x"][:, 0], r["x"][:, 2], color="tab:blue", lw=0.5, alpha=0.6)
nom, a = tube["nominal"], np.linspace(0, 2 * np.pi, 40)
for k in range(0, len(nom["t"]), 20):  # the active tube along the nominal run: radii sqrt(Q_ii)
    w = np.sqrt(nom["Qdiag"][k])
    ax.plot(np.full_like(a, nom["t"][k]), nom["q"][k, 0] + w[0] * np.cos(a),
            nom["q"][k, 2] + w[2] * np.sin(a), color="tab:green", lw=0.7)
T, Z = np.meshgrid([0, nom["t"][-1]], [0, 12])
ax.plot_surface(T, np.full_like(T, wall), Z, color="tab:red", alpha=0.2)  # p_x <= wall
ax.set(xlabel="t [s]", ylabel="p_x [m]", zlabel="p_z [m]",
       title="Fig. 4: tube MPC, %d disturbed runs and the nominal run's tube" % runs)
plt.savefig(sys.argv[2] if len(sys.argv) > 2 else "fig4_tube_mpc.png", dpi=120)
