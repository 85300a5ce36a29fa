"""Block elimination of the arrowhead mass matrix, generic over the scalar type.

    [ A    B_1 ... B_n ] [a  ]   [f_h]     A: 6x6 hub block, B_j: 6x2 hub-pendulum blocks,
    [ B_1^T D_1        ] [b_1] = [f_1]     D_j: 2x2 pendulum blocks (M is symmetric).
    [ ...        ...   ] [...]   [...]
    [ B_n^T        D_n ] [b_n]   [f_n]

Schur complement on the hub: (A - sum B_j D_j^-1 B_j^T) a = f_h - sum B_j D_j^-1 f_j, solved by
Cholesky (the complement of a positive definite matrix is positive definite), then
b_j = D_j^-1 (f_j - B_j^T a). Cost is linear in the number of pendula.

Written once over plain Python lists so that the CasADi emitter can run it on SX scalars (a
numeric solve inside the generated graph, never a symbolic inverse) and tests can run it on
floats. templates/c/model.c.j2 implements the same steps in C.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence


def solve_arrowhead(
    A: Sequence[Sequence],
    B: Sequence[Sequence[Sequence]],
    D: Sequence[Sequence[Sequence]],
    f_h: Sequence,
    f_p: Sequence[Sequence],
    sqrt: Callable,
) -> tuple[list, list[list]]:
    S = [[A[i][j] for j in range(6)] for i in range(6)]
    r = [f_h[i] for i in range(6)]
    Dinv_all = []
    for Bj, Dj, fj in zip(B, D, f_p, strict=True):
        det = Dj[0][0] * Dj[1][1] - Dj[0][1] * Dj[1][0]
        idet = 1.0 / det
        Dinv = [[Dj[1][1] * idet, -Dj[0][1] * idet], [-Dj[1][0] * idet, Dj[0][0] * idet]]
        Dinv_all.append(Dinv)
        # W = B_j D_j^-1 (6x2)
        W = [[Bj[i][0] * Dinv[0][k] + Bj[i][1] * Dinv[1][k] for k in range(2)] for i in range(6)]
        for i in range(6):
            r[i] = r[i] - (W[i][0] * fj[0] + W[i][1] * fj[1])
            for c in range(i + 1):  # S is symmetric; the Cholesky reads the lower triangle
                S[i][c] = S[i][c] - (W[i][0] * Bj[c][0] + W[i][1] * Bj[c][1])
    a = cholesky_solve(S, r, sqrt)
    b = []
    for Bj, Dinv, fj in zip(B, Dinv_all, f_p, strict=True):
        rhs = [fj[k] - sum(Bj[i][k] * a[i] for i in range(6)) for k in range(2)]
        b.append([Dinv[k][0] * rhs[0] + Dinv[k][1] * rhs[1] for k in range(2)])
    return a, b


def cholesky_solve(S: Sequence[Sequence], r: Sequence, sqrt: Callable) -> list:
    """Solve S a = r for symmetric positive definite S (lower triangle used). The reciprocals
    of the diagonal are formed once: n divisions instead of n(n+3)/2 (they are the slow,
    dependent operations)."""
    n = len(r)
    L = [[0.0] * n for _ in range(n)]
    inv = [0.0] * n
    for i in range(n):
        for j in range(i + 1):
            acc = S[i][j]
            for k in range(j):
                acc = acc - L[i][k] * L[j][k]
            if i == j:
                L[i][i] = sqrt(acc)
                inv[i] = 1.0 / L[i][i]
            else:
                L[i][j] = acc * inv[j]
    y = [0.0] * n
    for i in range(n):
        acc = r[i]
        for k in range(i):
            acc = acc - L[i][k] * y[k]
        y[i] = acc * inv[i]
    a = [0.0] * n
    for i in reversed(range(n)):
        acc = y[i]
        for k in range(i + 1, n):
            acc = acc - L[k][i] * a[k]
        a[i] = acc * inv[i]
    return a
