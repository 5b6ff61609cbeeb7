"""The paper's arm written out from Section 4 and modified DH, independently of the URDF and Pinocchio.

Used by the tests as a second derivation of M(θ) and G(θ).
"""

import numpy as np

# Section 4 of the paper, as printed
MASS = (6.04, 17.4, 35.0)
J = {  # (J_xx, J_yy, J_zz, J_xy, J_xz, J_yz) of links 1, 2, 3
    1: (0.317, 0.0169, 0.266, 0.0, 0.0, -0.012),
    2: (0.14, 0.609, 0.626, 0.007, -0.019, -0.0017),
    3: (0.862, 0.002, 0.35, 0.002, 0.001, 0.002),
}
COM = {1: (0.0, 0.143, 0.014), 2: (0.068, 0.006, 0.0), 3: (0.0, 0.3078, 0.0)}  # p_x, p_y, p_z of link k
L1 = 0.4318
# modified DH rows (alpha_{i-1}, a_{i-1}, d_i): the paper's alpha1, alpha2, alpha3 = 0, -90, 0 deg
DH = ((0.0, 0.0, 0.0), (-np.pi / 2, 0.0, 0.0), (0.0, L1, 0.0))
G0 = 9.81


def inertia_tensor(k):
    """Central inertia tensor of link k in frame k: products of inertia enter with a minus sign."""
    xx, yy, zz, xy, xz, yz = J[k]
    return np.array([[xx, -xy, -xz], [-xy, yy, -yz], [-xz, -yz, zz]])


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def frames(theta):
    """World rotation R_k and origin o_k of link frames 1..3 (Craig: RotX(α) TransX(a) RotZ(θ) TransZ(d))."""
    R, o = np.eye(3), np.zeros(3)
    out = []
    for (alpha, a, d), th in zip(DH, theta, strict=True):
        o = o + R @ np.array([a, 0.0, 0.0])
        R = R @ _rot_x(alpha) @ _rot_z(th)
        o = o + R @ np.array([0.0, 0.0, d])
        out.append((R.copy(), o.copy()))
    return out


def jacobians(theta):
    """(p_c, J_v, J_ω) of each link's centre of mass, from z_j × (p_c − o_j)."""
    fr = frames(theta)
    res = []
    for k, (R, o) in enumerate(fr, start=1):
        pc = o + R @ np.array(COM[k])
        Jv, Jw = np.zeros((3, 3)), np.zeros((3, 3))
        for j in range(k):
            Rj, oj = fr[j]
            z = Rj[:, 2]
            Jv[:, j] = np.cross(z, pc - oj)
            Jw[:, j] = z
        res.append((pc, Jv, Jw))
    return res


def mass_matrix(theta):
    """M = Σ m_k J_vkᵀ J_vk + J_ωkᵀ R_k I_k R_kᵀ J_ωk."""
    M = np.zeros((3, 3))
    for k, ((R, _), (_, Jv, Jw)) in enumerate(zip(frames(theta), jacobians(theta), strict=True), start=1):
        I_world = R @ inertia_tensor(k) @ R.T
        M += MASS[k - 1] * Jv.T @ Jv + Jw.T @ I_world @ Jw
    return M


def potential_energy(theta):
    """V = Σ m_k g z_ck (gravity 9.81 along −z)."""
    return sum(MASS[k] * G0 * pc[2] for k, (pc, _, _) in enumerate(jacobians(theta)))


def gravity(theta, eps=1e-6):
    """G = ∂V/∂θ by central differences of the potential energy."""
    theta = np.asarray(theta, dtype=float)
    return np.array(
        [(potential_energy(theta + eps * e) - potential_energy(theta - eps * e)) / (2 * eps) for e in np.eye(3)]
    )


def unit_factor(M, ordering):
    """M = F N Fᵀ by numpy's Cholesky, written here: F unit lower (loduha-ravani) or, through the
    reversal permutation, unit upper (jain-rodriguez)."""
    if ordering == "loduha-ravani":
        Lc = np.linalg.cholesky(M)
    else:
        Lc = np.linalg.cholesky(M[::-1, ::-1])[::-1, ::-1]
    return Lc / np.diag(Lc), np.diag(Lc) ** 2
