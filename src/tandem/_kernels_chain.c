/*
 * tandem._kernels, part: the rigid-body terms of eq 1 for a serial chain
 * (tandem.robots.chain). Not compiled on its own: _kernels.c includes it.
 *
 * The chain is the one Pinocchio built from the URDF, flattened by
 * tandem.robots.chain.chain_parameters into one float64 array:
 *
 *   header (20): n, frame_parent (1-based joint index), gravity (3),
 *                frame placement in its parent joint's frame: R (9, row-major), p (3),
 *                reserved (3)
 *   joint i (32 each): placement in the parent joint's frame: R (9), p (3);
 *                kind (0 revolute, 1 prismatic), axis in the joint frame (3);
 *                mass, centre of mass in the joint frame (3),
 *                rotational inertia about the centre of mass in the joint frame (9);
 *                armature; reserved (3)
 *
 * Every quantity is computed in the world frame, spatial vectors taken at the world's
 * origin and ordered [linear; angular] as in Pinocchio:
 *   S_i = [p_i × a_i; a_i] (revolute) or [a_i; 0] (prismatic), v_i = v_{i−1} + S_i q̇_i,
 *   a_i = a_{i−1} + (v_i ×ₘ S_i) q̇_i with a_0 = [−g; 0] (RNEA at q̈ = 0: C q̇ + G),
 *   f_i = I_i a_i + v_i ×* I_i v_i, τ_i = S_iᵀ Σ_{j ≥ i} f_j,
 *   D_ij = S_iᵀ (Σ_{k ≥ j} I_k) S_j for j ≥ i, plus the armature on the diagonal (CRBA),
 *   G_i = S_iᵀ Σ_{j ≥ i} I_j [−g; 0],
 *   J's column i at the end-effector origin p_e: [a_i × (p_e − p_i); a_i] or [a_i; 0].
 */

#define CHAIN_HEADER 20
#define CHAIN_JOINT 32
#define MAX_CHAIN 64

/* A body's spatial inertia about the world origin: mass m, first moment h = m c, and the
 * rotational inertia about the origin I_O (row-major 3×3). */
typedef struct {
    double m, h[3], io[9];
} WorldInertia;

/* f = I v for the spatial motion v = [lin; ang]: [m lin + ang × h; h × lin + I_O ang]. */
static void inertia_times(const WorldInertia *in, const double *v, double *f) {
    double t[3];
    cross3c(v + 3, in->h, t);
    for (int i = 0; i < 3; i++) f[i] = in->m * v[i] + t[i];
    cross3c(in->h, v, t);
    for (int i = 0; i < 3; i++)
        f[3 + i] = t[i] + in->io[3 * i] * v[3] + in->io[3 * i + 1] * v[4] + in->io[3 * i + 2] * v[5];
}

/* out = R a for R row-major 3×3. */
static void rotate3(const double *r, const double *a, double *out) {
    for (int i = 0; i < 3; i++) out[i] = r[3 * i] * a[0] + r[3 * i + 1] * a[1] + r[3 * i + 2] * a[2];
}

/* out = A B for row-major 3×3 matrices (out distinct from both). */
static void matmul3(const double *a, const double *b, double *out) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* The rotation by angle q about the unit axis (row-major 3×3, Rodrigues). */
static void axis_rotation(const double *axis, double q, double *out) {
    double s = sin(q), c = cos(q), w = 1.0 - c, x = axis[0], y = axis[1], z = axis[2];
    out[0] = c + x * x * w, out[1] = x * y * w - z * s, out[2] = x * z * w + y * s;
    out[3] = y * x * w + z * s, out[4] = c + y * y * w, out[5] = y * z * w - x * s;
    out[6] = z * x * w - y * s, out[7] = z * y * w + x * s, out[8] = c + z * z * w;
}

/* s · f for spatial vectors of 6. */
static double dot6(const double *s, const double *f) {
    return s[0] * f[0] + s[1] * f[1] + s[2] * f[2] + s[3] * f[3] + s[4] * f[4] + s[5] * f[5];
}

/* J̇ q̇ at the end-effector origin p_e (world-aligned, [linear; angular]): the classical
 * acceleration at q̈ = 0 of the point of the frame's body, from that body's spatial
 * acceleration (acc, with the gravity offset a_0 = [−g; 0] removed) and velocity:
 * a_p = a_O + α × p_e + ω × v_p, v_p = v_O + ω × p_e. */
static void frame_accel(const double *acc, const double *gravity, const double *vel,
                        const double *pe, double *out) {
    double a[3] = {acc[0] + gravity[0], acc[1] + gravity[1], acc[2] + gravity[2]}, t[3], vp[3];
    cross3c(vel + 3, pe, t);
    for (int k = 0; k < 3; k++) vp[k] = vel[k] + t[k];
    cross3c(acc + 3, pe, t);
    double u[3];
    cross3c(vel + 3, vp, u);
    for (int k = 0; k < 3; k++) out[k] = a[k] + t[k] + u[k], out[3 + k] = acc[3 + k];
}

/* The 3×3 block at (r, c) of a row-major 6×6 matrix m set to s·[a×]. */
static void skew_block(double *m, int r, int c, const double *a, double s) {
    double *b = m + 18 * r + 3 * c;
    b[0] = 0.0, b[1] = -s * a[2], b[2] = s * a[1];
    b[6] = s * a[2], b[7] = 0.0, b[8] = -s * a[0];
    b[12] = -s * a[1], b[13] = s * a[0], b[14] = 0.0;
}

/* out += B(I, v) = ½ [(v ×*) I − I (v ×) + (I v) ×̄*] (row-major 6×6), the body term of
 * the Christoffel-consistent factorisation C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i) (Echeandia and
 * Wensing 2021), with (h ×̄*) u = u ×* h. */
static void add_coriolis_inertia(const WorldInertia *in, const double *v, double *out) {
    double mi[36] = {0}, crf[36] = {0}, crm[36] = {0}, bar[36] = {0}, h[6];
    for (int k = 0; k < 3; k++) mi[7 * k] = in->m;
    skew_block(mi, 0, 1, in->h, -1.0);
    skew_block(mi, 1, 0, in->h, 1.0);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) mi[6 * (3 + r) + 3 + c] = in->io[3 * r + c];
    skew_block(crm, 0, 0, v + 3, 1.0), skew_block(crm, 0, 1, v, 1.0);
    skew_block(crm, 1, 1, v + 3, 1.0);
    skew_block(crf, 0, 0, v + 3, 1.0), skew_block(crf, 1, 0, v, 1.0);
    skew_block(crf, 1, 1, v + 3, 1.0);
    inertia_times(in, v, h);
    skew_block(bar, 0, 1, h, -1.0), skew_block(bar, 1, 0, h, -1.0);
    skew_block(bar, 1, 1, h + 3, -1.0);
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) {
            double x = bar[6 * r + c];
            for (int k = 0; k < 6; k++) x += crf[6 * r + k] * mi[6 * k + c] - mi[6 * r + k] * crm[6 * k + c];
            out[6 * r + c] += 0.5 * x;
        }
}

/* Column j and row j (left of the diagonal) of C, once the composite inertia comp and the
 * composite body term bsum hold the bodies j..n−1: with m = max(i, k),
 * C_ik = S_iᵀ (Σ_{l ≥ m} I_l Ṡ_k + Σ_{l ≥ m} B_l S_k). is = comp · S_j. */
static void coriolis_column(const WorldInertia *comp, const WorldInertia *body,
                            const double *vel, double *bsum, double (*s)[6],
                            double (*sdot)[6], int j, int n, const double *is,
                            double *coriolis) {
    add_coriolis_inertia(body, vel, bsum);
    double w[6], u[6];
    inertia_times(comp, sdot[j], w);
    for (int r = 0; r < 6; r++) {
        double x = 0.0, y = 0.0;
        for (int c = 0; c < 6; c++) x += bsum[6 * r + c] * s[j][c], y += bsum[6 * c + r] * s[j][c];
        w[r] += x, u[r] = y; /* w = Ic Ṡ_j + Bc S_j, u = Bcᵀ S_j */
    }
    for (int i = 0; i <= j; i++) coriolis[i * n + j] = dot6(s[i], w);
    for (int k = 0; k < j; k++) coriolis[j * n + k] = dot6(is, sdot[k]) + dot6(u, s[k]);
}

/* J̇ (6×n, row-major), the time derivative of the world-aligned Jacobian at the frame's
 * origin p_e: a joint's axis a_i and origin p_i are fixed in its body, so ȧ_i = ω_i × a_i
 * and ṗ_i = v_i + ω_i × p_i (v_i, ω_i: body i's spatial velocity at the world origin);
 * a revolute column [a × (p_e − p_i); a] changes at [ȧ × (p_e − p_i) + a × (ṗ_e − ṗ_i); ȧ],
 * a prismatic one [a; 0] at [ȧ; 0]. */
static void jacobian_rate(const double *prm, int n, int frame_parent, double (*s)[6],
                          double (*vels)[6], double (*pos)[3], const double *pe,
                          double *jdot) {
    double pe_dot[3], t[3];
    const double *ve = vels[frame_parent - 1];
    cross3c(ve + 3, pe, t);
    for (int k = 0; k < 3; k++) pe_dot[k] = ve[k] + t[k];
    for (int i = 0; i < n; i++) {
        double col[6] = {0, 0, 0, 0, 0, 0};
        if (i < frame_parent) {
            const double *w = vels[i] + 3;
            int revolute = prm[CHAIN_HEADER + CHAIN_JOINT * i + 12] == 0.0;
            const double *a = revolute ? s[i] + 3 : s[i];
            double a_dot[3];
            cross3c(w, a, a_dot);
            if (revolute) {
                double pi_dot[3], d[3], dd[3], u[3];
                cross3c(w, pos[i], t);
                for (int k = 0; k < 3; k++) {
                    pi_dot[k] = vels[i][k] + t[k];
                    d[k] = pe[k] - pos[i][k], dd[k] = pe_dot[k] - pi_dot[k];
                }
                cross3c(a_dot, d, t);
                cross3c(a, dd, u);
                for (int k = 0; k < 3; k++) col[k] = t[k] + u[k], col[3 + k] = a_dot[k];
            } else {
                memcpy(col, a_dot, sizeof a_dot);
            }
        }
        for (int r = 0; r < 6; r++) jdot[r * n + i] = col[r];
    }
}

/* The chain's terms at (q, q̇); see the file's comment. Returns 0 on a bad header. */
static int chain_compute(const double *prm, int n, const double *q, const double *qd,
                         double *mass, double *bias, double *grav, double *jac, double *pose,
                         double *coriolis, double *jdot_qd, double *jdot) {
    int frame_parent = (int)prm[1];
    const double *gravity = prm + 2;
    double rot[MAX_CHAIN][9], pos[MAX_CHAIN][3], s[MAX_CHAIN][6];
    WorldInertia body[MAX_CHAIN];
    double r_prev[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, p_prev[3] = {0, 0, 0};
    for (int i = 0; i < n; i++) {
        const double *jp = prm + CHAIN_HEADER + CHAIN_JOINT * i;
        const double *axis = jp + 13;
        double r_place[9], motion[9], tmp[9], t[3];
        matmul3(r_prev, jp, r_place); /* oR_parent · R_placement */
        rotate3(r_prev, jp + 9, t);
        for (int k = 0; k < 3; k++) pos[i][k] = p_prev[k] + t[k];
        if (jp[12] == 0.0) { /* revolute: the joint rotates its frame by q about the axis */
            axis_rotation(axis, q[i], motion);
            matmul3(r_place, motion, rot[i]);
        } else { /* prismatic: it translates its frame by q along the axis */
            memcpy(rot[i], r_place, sizeof r_place);
            rotate3(r_place, axis, t);
            for (int k = 0; k < 3; k++) pos[i][k] += q[i] * t[k];
        }
        double a[3];
        rotate3(rot[i], axis, a);
        if (jp[12] == 0.0) {
            cross3c(pos[i], a, s[i]);
            memcpy(s[i] + 3, a, sizeof a);
        } else {
            memcpy(s[i], a, sizeof a);
            s[i][3] = s[i][4] = s[i][5] = 0.0;
        }
        /* the body's inertia about the world origin */
        double m = jp[16], c[3], ic[9];
        rotate3(rot[i], jp + 17, c);
        for (int k = 0; k < 3; k++) c[k] += pos[i][k];
        matmul3(rot[i], jp + 20, tmp); /* R Ic Rᵀ */
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                ic[3 * r + k] = tmp[3 * r] * rot[i][3 * k] + tmp[3 * r + 1] * rot[i][3 * k + 1] +
                                tmp[3 * r + 2] * rot[i][3 * k + 2];
        double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        body[i].m = m;
        for (int k = 0; k < 3; k++) body[i].h[k] = m * c[k];
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                body[i].io[3 * r + k] = ic[3 * r + k] + m * ((r == k ? cc : 0.0) - c[r] * c[k]);
        memcpy(r_prev, rot[i], sizeof r_prev);
        memcpy(p_prev, pos[i], sizeof p_prev);
    }
    /* the end-effector frame on joint frame_parent */
    const double *fr = prm + 5, *fp = prm + 14;
    double re[9], pe[3];
    matmul3(rot[frame_parent - 1], fr, re);
    rotate3(rot[frame_parent - 1], fp, pe);
    for (int k = 0; k < 3; k++) pe[k] += pos[frame_parent - 1][k];
    for (int r = 0; r < 3; r++) {
        for (int k = 0; k < 3; k++) pose[4 * r + k] = re[3 * r + k];
        pose[4 * r + 3] = pe[r];
    }
    pose[12] = pose[13] = pose[14] = 0.0, pose[15] = 1.0;
    for (int i = 0; i < n; i++) {
        double col[6] = {0, 0, 0, 0, 0, 0};
        if (i < frame_parent) {
            const double *a = s[i] + 3;
            if (prm[CHAIN_HEADER + CHAIN_JOINT * i + 12] == 0.0) {
                double d[3] = {pe[0] - pos[i][0], pe[1] - pos[i][1], pe[2] - pos[i][2]};
                cross3c(a, d, col);
                memcpy(col + 3, a, 3 * sizeof(double));
            } else {
                memcpy(col, s[i], 3 * sizeof(double));
            }
        }
        for (int r = 0; r < 6; r++) jac[r * n + i] = col[r];
    }
    /* RNEA at q̈ = 0 and gravity, forward: velocities and accelerations */
    double vel[6] = {0, 0, 0, 0, 0, 0}, acc[6] = {-gravity[0], -gravity[1], -gravity[2], 0, 0, 0};
    double force[MAX_CHAIN][6], gforce[MAX_CHAIN][6], vels[MAX_CHAIN][6], sdot[MAX_CHAIN][6];
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < 6; k++) vel[k] += s[i][k] * qd[i];
        double vs[6], t1[3], t2[3]; /* v ×ₘ S = [ω × s_lin + v_lin × s_ang; ω × s_ang] */
        cross3c(vel + 3, s[i], t1);
        cross3c(vel, s[i] + 3, t2);
        for (int k = 0; k < 3; k++) vs[k] = t1[k] + t2[k];
        cross3c(vel + 3, s[i] + 3, vs + 3);
        for (int k = 0; k < 6; k++) acc[k] += vs[k] * qd[i];
        memcpy(vels[i], vel, sizeof vel);
        memcpy(sdot[i], vs, sizeof vs); /* Ṡ_i = v_i ×ₘ S_i */
        if (jdot_qd && i == frame_parent - 1) frame_accel(acc, gravity, vel, pe, jdot_qd);
        double ia[6], iv[6];
        inertia_times(&body[i], acc, ia);
        inertia_times(&body[i], vel, iv);
        /* v ×* f = [ω × f_lin; ω × f_ang + v_lin × f_lin] */
        cross3c(vel + 3, iv, t1);
        for (int k = 0; k < 3; k++) force[i][k] = ia[k] + t1[k];
        cross3c(vel + 3, iv + 3, t1);
        cross3c(vel, iv, t2);
        for (int k = 0; k < 3; k++) force[i][3 + k] = ia[3 + k] + t1[k] + t2[k];
        double g_lin[6] = {-gravity[0], -gravity[1], -gravity[2], 0, 0, 0};
        inertia_times(&body[i], g_lin, gforce[i]);
    }
    if (jdot) jacobian_rate(prm, n, frame_parent, s, vels, pos, pe, jdot);
    /* backward: the subtree's force and composite inertia */
    WorldInertia comp = {.m = 0.0, .h = {0, 0, 0}, .io = {0, 0, 0, 0, 0, 0, 0, 0, 0}};
    double fsum[6] = {0, 0, 0, 0, 0, 0}, gsum[6] = {0, 0, 0, 0, 0, 0}, bsum[36] = {0};
    for (int j = n - 1; j >= 0; j--) {
        for (int k = 0; k < 6; k++) fsum[k] += force[j][k], gsum[k] += gforce[j][k];
        bias[j] = dot6(s[j], fsum);
        grav[j] = dot6(s[j], gsum);
        comp.m += body[j].m;
        for (int k = 0; k < 3; k++) comp.h[k] += body[j].h[k];
        for (int k = 0; k < 9; k++) comp.io[k] += body[j].io[k];
        double is[6];
        inertia_times(&comp, s[j], is); /* (Σ_{k ≥ j} I_k) S_j */
        for (int i = 0; i <= j; i++) {
            double value = dot6(s[i], is);
            mass[i * n + j] = value;
            mass[j * n + i] = value;
        }
        mass[j * n + j] += prm[CHAIN_HEADER + CHAIN_JOINT * j + 29];
        if (coriolis) coriolis_column(&comp, &body[j], vels[j], bsum, s, sdot, j, n, is, coriolis);
    }
    return 1;
}

/* The number of joints of the chain parameters at prm, with `available` numbers from
 * there, or 0 when they do not have a chain's layout (see the file's comment). */
static int chain_length(const double *prm, Py_ssize_t available) {
    if (available < CHAIN_HEADER || !(prm[0] >= 1.0 && prm[0] <= (double)MAX_CHAIN)) return 0;
    int n = (int)prm[0];
    if ((double)n != prm[0] || CHAIN_HEADER + CHAIN_JOINT * (Py_ssize_t)n > available ||
        !(prm[1] >= 1.0 && prm[1] <= (double)n))
        return 0;
    return n;
}

/* Take one chain's parameter array (exactly its layout) into *prm: its joint count, or 0. */
static int take_chain(Buffers *b, PyObject *obj, double **prm) {
    *prm = take(b, obj, 0, 1, -1, -1);
    if (!*prm) return 0;
    Py_ssize_t size = extent(b, b->count - 1, 0);
    int n = chain_length(*prm, size);
    return n && size == CHAIN_HEADER + CHAIN_JOINT * (Py_ssize_t)n ? n : 0;
}

/* chain_terms(params, q (n), qd (n), out mass (n,n), out bias (n), out gravity (n),
 *             out jacobian (6,n), out pose (4,4)) -> True or None. */
static PyObject *chain_terms(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "chain_terms takes 8 arguments");
        return NULL;
    }
    Buffers b = {.count = 0};
    double *prm;
    int n = take_chain(&b, args[0], &prm);
    if (!n) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    double *q = take(&b, args[1], 0, 1, n, -1), *qd = take(&b, args[2], 0, 1, n, -1);
    double *mass = take(&b, args[3], 1, 2, n, n), *bias = take(&b, args[4], 1, 1, n, -1);
    double *grav = take(&b, args[5], 1, 1, n, -1), *jac = take(&b, args[6], 1, 2, 6, n);
    double *pose = take(&b, args[7], 1, 2, 4, 4);
    if (!q || !qd || !mass || !bias || !grav || !jac || !pose) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    chain_compute(prm, n, q, qd, mass, bias, grav, jac, pose, NULL, NULL, NULL);
    release_all(&b);
    Py_RETURN_TRUE;
}

/* chain_dynamics(params, q (n), qd (n), out mass (n,n), out coriolis (n,n),
 *                out gravity (n), out bias (n), out jacobian (6,n), out J̇q̇ (6),
 *                out pose (4,4), out J̇ (6,n) or None) -> True or None: chain_terms' terms
 * with C (Christoffel form) and J̇ q̇, as ArmModel.dynamics returns them, and J̇. */
static PyObject *chain_dynamics(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 11) {
        PyErr_SetString(PyExc_TypeError, "chain_dynamics takes 11 arguments");
        return NULL;
    }
    Buffers b = {.count = 0};
    double *prm;
    int n = take_chain(&b, args[0], &prm);
    if (!n) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    double *q = take(&b, args[1], 0, 1, n, -1), *qd = take(&b, args[2], 0, 1, n, -1);
    double *mass = take(&b, args[3], 1, 2, n, n), *cor = take(&b, args[4], 1, 2, n, n);
    double *grav = take(&b, args[5], 1, 1, n, -1), *bias = take(&b, args[6], 1, 1, n, -1);
    double *jac = take(&b, args[7], 1, 2, 6, n), *jdq = take(&b, args[8], 1, 1, 6, -1);
    double *pose = take(&b, args[9], 1, 2, 4, 4);
    double *jdot = args[10] == Py_None ? NULL : take(&b, args[10], 1, 2, 6, n);
    if (!q || !qd || !mass || !cor || !grav || !bias || !jac || !jdq || !pose ||
        (args[10] != Py_None && !jdot)) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    chain_compute(prm, n, q, qd, mass, bias, grav, jac, pose, cor, jdq, jdot);
    release_all(&b);
    Py_RETURN_TRUE;
}
