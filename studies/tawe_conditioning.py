"""Map the TAWE input Jacobian over the wrist ROM and write it as a PNG.

    python -m studies.tawe_conditioning [--out out/tawe] [--n 31]

J_u = ∂(θ_J1, θ_J2)/∂(q1, q2) maps motor torques to wrist generalized torques (τ = J_uᵀ u). The authors
refuse configurations whose eigenvalue ratio |λ_min|/|λ_max| is below 0.05; we map that ratio and the
singular-value ratio σ_min/σ_max (the conditioning proper) over FE ±75°, RUD −45°..25°.
"""
from __future__ import annotations

import argparse
import pathlib
from typing import TYPE_CHECKING

import matplotlib

if TYPE_CHECKING:
    from collections.abc import Sequence

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from wrist_gym import Wrist  # noqa: E402


def conditioning_map(n: int = 31) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    wrist = Wrist(exo="tawe")
    fe = np.radians(np.linspace(-75, 75, n))
    rud = np.radians(np.linspace(-45, 25, n))
    eig_ratio = np.empty((n, n))
    sv_ratio = np.empty((n, n))
    for i, q2 in enumerate(tqdm(rud, desc="RUD rows", leave=False)):
        # sweep each row from neutral outwards so the loop closure continues smoothly
        for j in np.argsort(np.abs(fe)):
            wrist.set_angles(fe[j], q2)
            jacobian = wrist.input_jacobian()
            eig = np.abs(np.linalg.eigvals(jacobian))
            sv = np.linalg.svd(jacobian, compute_uv=False)
            eig_ratio[i, j], sv_ratio[i, j] = eig.min() / eig.max(), sv[-1] / sv[0]
    return fe, rud, eig_ratio, sv_ratio


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/tawe")
    parser.add_argument("--n", type=int, default=31, help="grid points per axis")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fe, rud, eig_ratio, sv_ratio = conditioning_map(args.n)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, values, title in ((axes[0], eig_ratio, r"eigenvalue ratio $|\lambda_{min}|/|\lambda_{max}|$"),
                              (axes[1], sv_ratio, r"singular-value ratio $\sigma_{min}/\sigma_{max}$")):
        mesh = ax.pcolormesh(np.degrees(fe), np.degrees(rud), values, shading="auto", cmap="magma", vmin=0)
        ax.contour(np.degrees(fe), np.degrees(rud), values, levels=[0.05], colors="cyan")
        fig.colorbar(mesh, ax=ax)
        ax.set_title(title)
        ax.set_xlabel("FE q1 [deg] (extension > 0)")
        ax.set_ylabel("RUD q2 [deg] (radial > 0)")
    fig.suptitle("TAWE input Jacobian over the wrist ROM (cyan: the authors' 0.05 limit)")
    fig.tight_layout()
    path = out / "tawe_input_jacobian.png"
    fig.savefig(path, dpi=120)
    for name, values in (("eigenvalue", eig_ratio), ("singular-value", sv_ratio)):
        i, j = np.unravel_index(values.argmin(), values.shape)
        print(f"{name} ratio: min {values.min():.3f} at FE {np.degrees(fe[j]):.0f}°, RUD {np.degrees(rud[i]):.0f}°; "
              f"median {np.median(values):.3f}; at neutral {values[np.abs(rud).argmin(), np.abs(fe).argmin()]:.3f}")
    print(f"wrote {path.resolve()}")


if __name__ == "__main__":
    main()
