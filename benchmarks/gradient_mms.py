"""Error against mesh size and wall time of the strain-gradient operator (fem/gradient_mms.py):
DG1 and DG2 strain on n x n triangles, the interior penalty beta = 10 (and beta = 3, 30 on DG1:
the penalty's effect on the error).

    python -m benchmarks.gradient_mms   -> results/benchmarks/gradient_mms.csv
"""

from __future__ import annotations

from benchmarks.common import RESULTS, write_csv
from gsh_fem.fem import gradient_mms
from gsh_fem.material import load_material


def main() -> None:
    mat = load_material().with_(d=0.1, gradient_length=2.0)  # l_g = 0.2 m on the unit square
    rows = []
    for degree, penalty, ns in (
        (1, 10.0, (4, 8, 16, 32)),
        (2, 10.0, (4, 8, 16, 32)),
        (1, 3.0, (8, 16, 32)),
        (1, 30.0, (8, 16, 32)),
    ):
        rs = [gradient_mms.solve(mat, n, degree, penalty) for n in ns]
        l2, h1 = gradient_mms.orders(rs, "L2"), gradient_mms.orders(rs, "H1")
        for k, r in enumerate(rs):
            o = (l2[k - 1], h1[k - 1]) if k else (float("nan"), float("nan"))
            rows.append({**r, "order_L2": o[0], "order_H1": o[1]})
            print(
                f"DG{degree} beta {penalty:4g} n {r['n']:3d} dofs {r['dofs']:6d}: L2 {r['L2']:.3e} (order "
                f"{o[0]:.2f}), H1 {r['H1']:.3e} ({o[1]:.2f}), Newton {r['newton']}, {r['seconds']:.3f} s",
                flush=True,
            )
    write_csv(RESULTS / "gradient_mms.csv", rows)


if __name__ == "__main__":
    main()
