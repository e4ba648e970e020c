"""Small pieces shared by tests (not a test module)."""


def rk4_hold(q, qd, u, acc, K, substeps=2):
    """Advance a scalar plant ``q'' = acc(q, u)`` over one control period ``K`` by ``substeps``
    classical RK4 steps with the input ``u`` held (zero-order hold). Returns ``(q, qd)``."""
    h = K / substeps
    for _ in range(substeps):
        k1q, k1v = qd, acc(q, u)
        k2q, k2v = qd + 0.5 * h * k1v, acc(q + 0.5 * h * k1q, u)
        k3q, k3v = qd + 0.5 * h * k2v, acc(q + 0.5 * h * k2q, u)
        k4q, k4v = qd + h * k3v, acc(q + h * k3q, u)
        q, qd = (
            q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v),
        )
    return q, qd
