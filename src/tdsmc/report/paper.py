"""The paper's own numbers, quoted: Table 1 (parameters), Table 2 (RMSE), the printed
settling-time bounds (Remark 1, section 4) and the section 4 figures' windows."""

from __future__ import annotations

#: Table 2 of the paper: RMSE (rad) over 2-20 s, joints 1-3
PAPER_RMSE: dict[str, tuple[float, float, float]] = {
    "ntsmc": (3.817e-5, 5.737e-5, 2.907e-4),
    "nftsmc": (3.725e-5, 5.221e-5, 2.435e-4),
    "gntsmc": (3.306e-5, 2.812e-5, 4.827e-5),
    "proposed": (3.822e-8, 1.065e-7, 9.174e-8),
}
#: printed settling-time bounds (s): Remark 1 and section 4
PAPER_BOUNDS: dict[str, float] = {
    "MT1": 2.67,
    "MT2": 1.73,
    "MT3": 1.21,
    "T_s": 0.97,
    "T_r": 1.28,
    "T_c": 2.96,
    "T_max": 5.21,
}
#: section 4: "The convergence time of the proposed method is approximately 0.3 s for all
#: three joints"
PAPER_CONVERGENCE_S = 0.3
#: section 4: the zoomed views of Figures 7, 8 cover the first 0.6 s
ZOOM_S = 0.6
#: Remark 1 initial states of our Figure 1
REMARK1_Y0 = (0.5, 2.0, 10.0, 100.0)

# Table 1 in the paper's grouping: (controller, [(field, symbol (HTML), paper value, diag?)])
_T1_ROWS: list[tuple[str, list[tuple[str, str, object, bool]]]] = [
    (
        "ntsmc",
        [
            ("H", "H", 0.3, True),
            ("kappa1", "κ<sub>1</sub>", 14.0, True),
            ("kappa2", "κ<sub>2</sub>", 5.0, True),
            ("zeta1", "ζ<sub>1</sub>", 7, False),
            ("zeta2", "ζ<sub>2</sub>", 5, False),
        ],
    ),
    (
        "nftsmc",
        [
            ("K", "K", 5.0, True),
            ("T", "T", 0.3, True),
            ("kappa1", "κ<sub>1</sub>", 14.0, True),
            ("kappa2", "κ<sub>2</sub>", 5.0, True),
            ("h1", "ħ<sub>1</sub>", 1.61, False),
            ("h2", "ħ<sub>2</sub>", 1.4, False),
        ],
    ),
    (
        "gntsmc",
        [
            ("rho1", "ρ<sub>1i</sub>", 5.0, False),
            ("rho2", "ρ<sub>2i</sub>", 0.1, False),
            ("z1", "z<sub>1i</sub>", 2.0, False),
            ("t_bar", "t̄", 0.05, False),
            ("Xi", "Ξ", 0.5, False),
            ("kappa3_bar", "κ̄<sub>3i</sub>", 20.0, False),
            ("L", "L<sub>i</sub>", 5000.0, False),
        ],
    ),
    (
        "proposed",
        [
            ("J_bar", "J̄", (0.4, 0.4, 0.2), True),
            ("zeta_bar", "ζ̄<sub>i</sub>", 50.0, False),
            ("xi_bar", "ξ̄<sub>i</sub>", 0.001, False),
        ],
    ),
    (
        "proposed",
        [
            ("m3", "m<sub>3i</sub>", 2.0, False),
            ("m4", "m<sub>4i</sub>", 2.0, False),
            ("l3", "l<sub>3</sub>", 1.5, False),
            ("l4", "l<sub>4</sub>", 0.7, False),
            ("a1", "a<sub>1</sub>", 0.4, False),
            ("r1", "r<sub>1</sub>", 5.0, False),
            ("h1", "h<sub>1</sub>", 2, False),
        ],
    ),
    (
        "proposed",
        [
            ("m5", "m<sub>5i</sub>", 5.0, False),
            ("m6", "m<sub>6i</sub>", 5.0, False),
            ("l5", "l<sub>5</sub>", 1.25, False),
            ("l6", "l<sub>6</sub>", 0.8, False),
            ("a2", "a<sub>2</sub>", 0.4, False),
            ("r2", "r<sub>2</sub>", 5.0, False),
            ("h2", "h<sub>2</sub>", 2, False),
            ("chi", "χ", 1e-5, False),
        ],
    ),
    (
        "proposed",
        [
            ("m7", "m<sub>7i</sub>", 3.0, False),
            ("m8", "m<sub>8i</sub>", 3.0, False),
            ("l7", "l<sub>7</sub>", 1.25, False),
            ("l8", "l<sub>8</sub>", 0.8, False),
            ("a3", "a<sub>3</sub>", 0.3, False),
            ("r3", "r<sub>3</sub>", 100.0, False),
            ("h3", "h<sub>3</sub>", 4, False),
            ("dW_bar", "ΔW̄", 0.008, False),
        ],
    ),
]
