"""The hybrid odometry's Gauss-Newton loop compiled (Numba): one pass over the points per iteration.

The same terms as `subpixel_odometry` describes, point by point: project, sample the target bilinearly (exact
weights), photometric and depth residuals with their Huber weights, the 6x6 normal equations summed in float64 in
point order, solved by Gaussian elimination, the step applied as a left-multiplied twist (Rodrigues). The
projection stays in float32, as the images are (in float64 a point on the last row projects a rounding beyond it).
Written as numpy, an iteration was about a hundred array passes with their temporaries; on two real fr1/rpy frames
it took 1.76 / 0.49 / 0.34 / 0.35 ms at 320 / 160 / 80 / 40 px wide (the small levels all call overhead), here
1.39 / 0.34 / 0.09 / 0.03 ms, and the poses agree to 1e-7 (exact bilinear weights instead of OpenCV's 1/32 px).
The result depends only on the inputs: the sums run in a fixed order, and without fastmath the compiler neither
reorders nor fuses floating-point operations. The loop releases the GIL, so loop registrations on threads run side
by side.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OK, TOO_FEW_INLIERS, SINGULAR = 0, 1, 2


@njit(cache=True, nogil=True)
def _solve6(H: np.ndarray, g: np.ndarray, out: np.ndarray) -> bool:
    """out = H^-1 g by Gaussian elimination with partial pivoting; False where a pivot is zero."""
    A = H.copy()
    b = g.copy()
    for k in range(6):
        p = k
        for i in range(k + 1, 6):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if A[p, k] == 0.0:
            return False
        if p != k:
            for j in range(6):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, 6):
            f = A[i, k] / A[k, k]
            for j in range(k, 6):
                A[i, j] -= f * A[k, j]
            b[i] -= f * b[k]
    for k in range(5, -1, -1):
        s = b[k]
        for j in range(k + 1, 6):
            s -= A[k, j] * out[j]
        out[k] = s / A[k, k]
    return True


@njit(cache=True, nogil=True)
def _twist(xi: np.ndarray) -> np.ndarray:
    """exp of a twist (rotation vector, translation) as OpenCV's Rodrigues builds the rotation."""
    E = np.eye(4)
    theta = math.sqrt(xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2])
    if theta >= 2.220446049250313e-16:
        kx, ky, kz = xi[0] / theta, xi[1] / theta, xi[2] / theta
        c, s = math.cos(theta), math.sin(theta)
        C = 1.0 - c
        E[0, 0], E[0, 1], E[0, 2] = c + C * kx * kx, C * kx * ky - s * kz, C * kx * kz + s * ky
        E[1, 0], E[1, 1], E[1, 2] = C * ky * kx + s * kz, c + C * ky * ky, C * ky * kz - s * kx
        E[2, 0], E[2, 1], E[2, 2] = C * kz * kx - s * ky, C * kz * ky + s * kx, c + C * kz * kz
    E[0, 3], E[1, 3], E[2, 3] = xi[3], xi[4], xi[5]
    return E


@njit(cache=True, nogil=True)
def _compose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A @ B for 4x4 matrices, summed in index order (no BLAS)."""
    C = np.zeros((4, 4))
    for i in range(4):
        for j in range(4):
            s = 0.0
            for k in range(4):
                s += A[i, k] * B[k, j]
            C[i, j] = s
    return C


@njit(cache=True, nogil=True, inline="always")
def _huber(r: float, delta: float) -> float:
    """The Huber weight min(1, delta / |r|), dividing only beyond delta."""
    a = abs(r)
    return 1.0 if a <= delta else delta / a


@njit(cache=True, nogil=True)
def refine(xyz: np.ndarray, src_grey: np.ndarray, first: np.ndarray, second: np.ndarray,
           fx: float, fy: float, cx: float, cy: float, T0: np.ndarray, max_iterations: int, trunc: float,
           depth_delta: float, intensity_delta: float, sqrt_lam: float, typical_z: float, tolerance_px: float,
           pixels: int) -> tuple[np.ndarray, float, int, int]:
    """(T, fitness at the last linearisation, iterations run, status: OK / TOO_FEW_INLIERS / SINGULAR).

    `first` / `second`: the target's (rows, cols, 4) maps (grey, d grey/du, d grey/dv, depth) and (d depth/du,
    d depth/dv, valid, 0)."""
    rows, cols = first.shape[0], first.shape[1]
    n = xyz.shape[1]
    T = T0.copy()
    H = np.zeros((6, 6))
    g = np.zeros(6)
    xi = np.zeros(6)
    fitness = 0.0
    iterations = 0
    fx32, fy32, cx32, cy32 = np.float32(fx), np.float32(fy), np.float32(cx), np.float32(cy)
    for _ in range(max(1, max_iterations)):
        iterations += 1
        # the normal equations' upper triangle and right-hand side, as scalars the compiler keeps in registers
        h00 = h01 = h02 = h03 = h04 = h05 = h11 = h12 = h13 = h14 = h15 = h22 = h23 = h24 = 0.0
        h25 = h33 = h34 = h35 = h44 = h45 = h55 = g0 = g1 = g2 = g3 = g4 = g5 = 0.0
        inliers = 0
        # The projection in float32, as the pyramid's images are: a point on the last row or column projects onto
        # it, not a rounding beyond it.
        R = T[:3, :].astype(np.float32)
        for k in range(n):
            px, py, pz = xyz[0, k], xyz[1, k], xyz[2, k]
            x32 = R[0, 0] * px + R[0, 1] * py + R[0, 2] * pz + R[0, 3]
            y32 = R[1, 0] * px + R[1, 1] * py + R[1, 2] * pz + R[1, 3]
            z32 = R[2, 0] * px + R[2, 1] * py + R[2, 2] * pz + R[2, 3]
            if z32 <= 0:
                continue
            invz32 = np.float32(1) / z32
            u32 = fx32 * x32 * invz32 + cx32
            v32 = fy32 * y32 * invz32 + cy32
            if not (u32 >= 0 and u32 <= cols - 1 and v32 >= 0 and v32 <= rows - 1):
                continue
            x, y, z, invz, u, v = float(x32), float(y32), float(z32), float(invz32), float(u32), float(v32)
            u0, v0 = int(u), int(v)
            a, b = u - u0, v - v0
            u1 = u0 + 1 if a > 0.0 else u0
            v1 = v0 + 1 if b > 0.0 else v0
            w00, w01, w10, w11 = (1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b
            # valid depth and gradients under (nearly) all the weight: a projection a rounding short of a pixel
            # centre puts ~1e-7 of its weight on the pixel before, which must not reject it
            valid = w00 * second[v0, u0, 2] + w01 * second[v0, u1, 2] + w10 * second[v1, u0, 2] \
                + w11 * second[v1, u1, 2]
            if valid <= 0.999:
                continue
            depth = (w00 * first[v0, u0, 3] + w01 * first[v0, u1, 3] + w10 * first[v1, u0, 3]
                     + w11 * first[v1, u1, 3])
            diff_depth = depth - z
            if abs(diff_depth) > trunc:
                continue
            inliers += 1
            grey = w00 * first[v0, u0, 0] + w01 * first[v0, u1, 0] + w10 * first[v1, u0, 0] + w11 * first[v1, u1, 0]
            gx = w00 * first[v0, u0, 1] + w01 * first[v0, u1, 1] + w10 * first[v1, u0, 1] + w11 * first[v1, u1, 1]
            gy = w00 * first[v0, u0, 2] + w01 * first[v0, u1, 2] + w10 * first[v1, u0, 2] + w11 * first[v1, u1, 2]
            dx = w00 * second[v0, u0, 0] + w01 * second[v0, u1, 0] + w10 * second[v1, u0, 0] + w11 * second[v1, u1, 0]
            dy = w00 * second[v0, u0, 1] + w01 * second[v0, u1, 1] + w10 * second[v1, u0, 1] + w11 * second[v1, u1, 1]
            fxz, fyz = fx * sqrt_lam * invz, fy * sqrt_lam * invz
            for term in range(2):
                if term == 0:  # photometric: the target's grey against the source pixel's
                    r = (grey - src_grey[k]) * sqrt_lam
                    c0, c1 = gx * fxz, gy * fyz
                    delta = intensity_delta
                else:  # geometric: the target's depth at the projection against the moved point's own z
                    r = diff_depth * sqrt_lam
                    c0, c1 = dx * fxz, dy * fyz
                    delta = depth_delta
                c2 = -(c0 * x + c1 * y) * invz
                j0, j1, j2, j3, j4, j5 = y * c2 - z * c1, z * c0 - x * c2, x * c1 - y * c0, c0, c1, c2
                if term == 1:  # the depth residual's own dependence on the moved point's z
                    j0 -= y * sqrt_lam
                    j1 += x * sqrt_lam
                    j5 -= sqrt_lam
                w = _huber(r, delta)
                wj0, wj1, wj2, wj3, wj4, wj5 = w * j0, w * j1, w * j2, w * j3, w * j4, w * j5
                h00 += wj0 * j0
                h01 += wj0 * j1
                h02 += wj0 * j2
                h03 += wj0 * j3
                h04 += wj0 * j4
                h05 += wj0 * j5
                h11 += wj1 * j1
                h12 += wj1 * j2
                h13 += wj1 * j3
                h14 += wj1 * j4
                h15 += wj1 * j5
                h22 += wj2 * j2
                h23 += wj2 * j3
                h24 += wj2 * j4
                h25 += wj2 * j5
                h33 += wj3 * j3
                h34 += wj3 * j4
                h35 += wj3 * j5
                h44 += wj4 * j4
                h45 += wj4 * j5
                h55 += wj5 * j5
                g0 += wj0 * r
                g1 += wj1 * r
                g2 += wj2 * r
                g3 += wj3 * r
                g4 += wj4 * r
                g5 += wj5 * r
        upper = (h00, h01, h02, h03, h04, h05, h11, h12, h13, h14, h15, h22, h23, h24, h25, h33, h34, h35, h44, h45, h55)
        m = 0
        for i in range(6):
            for j in range(i, 6):
                H[i, j] = H[j, i] = upper[m]
                m += 1
        g[0], g[1], g[2], g[3], g[4], g[5] = g0, g1, g2, g3, g4, g5
        fitness = inliers / pixels
        if inliers < 6:
            return T, fitness, iterations, TOO_FEW_INLIERS
        if not _solve6(H, g, xi):
            return T, fitness, iterations, SINGULAR
        for i in range(6):
            xi[i] = -xi[i]
        T = _compose(_twist(xi), T)
        rotation = math.sqrt(xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2])
        translation = math.sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5])
        if (rotation + translation / typical_z) * fx < tolerance_px:
            break
    return T, fitness, iterations, OK
