/*
 * tandem._kernels, part: the carry controller's sensors, shares and laws (tandem.control.carry).
 * Not compiled on its own: _kernels.c includes it (one translation unit, so the buffer
 * helpers stay static). See _kernels.c for the conventions.
 */
/* --- the carry controller (tandem.control.carry, tandem.control.carry_step) ----------- */

static void cross3c(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* out (n) = Jᵀ w for J 6×n row-major. */
static void jt_times(const double *jac, int n, const double *w, double *out) {
    for (int i = 0; i < n; i++) out[i] = 0.0;
    for (int r = 0; r < 6; r++) {
        const double *row = jac + (Py_ssize_t)r * n;
        for (int i = 0; i < n; i++) out[i] += row[i] * w[r];
    }
}

/* The rotation vector of a rotation matrix (row-major 3×3), as control.path.rotation_log. */
static void rotation_log3(const double *r, double *out) {
    double c = 0.5 * (r[0] + r[4] + r[8] - 1.0);
    double ax = r[7] - r[5], ay = r[2] - r[6], az = r[3] - r[1]; /* 2 sin θ n */
    if (c > 1.0 - 1e-12) {
        out[0] = 0.5 * ax, out[1] = 0.5 * ay, out[2] = 0.5 * az;
        return;
    }
    if (c > -0.99) {
        double angle = acos(c), k = angle / (2.0 * sin(angle));
        out[0] = k * ax, out[1] = k * ay, out[2] = k * az;
        return;
    }
    double angle = acos(c < -1.0 ? -1.0 : c);
    double sym[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            sym[3 * i + j] = 0.5 * (r[3 * i + j] + r[3 * j + i]) - (i == j ? c : 0.0);
    int col = 0;
    for (int i = 1; i < 3; i++)
        if (sym[4 * i] > sym[4 * col]) col = i;
    double scale = sym[4 * col] * (1.0 - c); /* sym = (1 − cos θ) n nᵀ */
    double norm = sqrt(scale > 1e-300 ? scale : 1e-300);
    double n[3] = {sym[col] / norm, sym[3 + col] / norm, sym[6 + col] / norm};
    if (n[0] * ax + n[1] * ay + n[2] * az < 0.0) n[0] = -n[0], n[1] = -n[1], n[2] = -n[2];
    out[0] = angle * n[0], out[1] = angle * n[1], out[2] = angle * n[2];
}

/* The rotation matrix (row-major) of a rotation vector, as control.path.rotation_exp. */
static void rotation_exp3(const double *v, double *out) {
    double angle = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (angle < 1e-12) {
        for (int i = 0; i < 9; i++) out[i] = (i % 4 == 0) ? 1.0 : 0.0;
        return;
    }
    double x = v[0] / angle, y = v[1] / angle, z = v[2] / angle;
    double s = sin(angle), c = cos(angle), w = 1.0 - c;
    out[0] = c + x * x * w, out[1] = x * y * w - z * s, out[2] = x * z * w + y * s;
    out[3] = y * x * w + z * s, out[4] = c + y * y * w, out[5] = y * z * w - x * s;
    out[6] = z * x * w - y * s, out[7] = z * y * w + x * s, out[8] = c + z * z * w;
}

/* The positioning law of pose_pd (below) for one arm of n joints. */
static void pose_pd_core(const double *jac, const double *grav, const double *pose,
                         const double *qd, const double *target, const double *tw,
                         const double *gains, Py_ssize_t n, double *tau, double *err) {
    double rel[9], u[6];
    for (int i = 0; i < 3; i++) /* R_d Rᵀ */
        for (int j = 0; j < 3; j++)
            rel[3 * i + j] = target[4 * i] * pose[4 * j] + target[4 * i + 1] * pose[4 * j + 1] +
                             target[4 * i + 2] * pose[4 * j + 2];
    for (int i = 0; i < 3; i++) err[i] = target[4 * i + 3] - pose[4 * i + 3];
    rotation_log3(rel, err + 3);
    for (int r = 0; r < 6; r++) {
        double twist = 0.0;
        for (Py_ssize_t i = 0; i < n; i++) twist += jac[r * n + i] * qd[i];
        u[r] = gains[r] * err[r] - gains[6 + r] * (twist - tw[r]);
    }
    jt_times(jac, (int)n, u, tau);
    for (Py_ssize_t i = 0; i < n; i++) tau[i] += grav[i];
}

/* pose_pd(J (6,n), gravity (n), pose (4,4), qd (n), target (4,4), target_twist (6),
 *         gains (12): [kp (6), kv (6)], out tau (n), out error (6)) -> True or None.
 * The positioning law of both arms before the carry (eq 3 without a feed-forward):
 * e = [p_d − p; log(R_d Rᵀ)], τ = Jᵀ [K_p e − K_v (J q̇ − ẋ_d)] + G. */
static PyObject *pose_pd(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "pose_pd takes 9 arguments");
        return NULL;
    }
    Buffers b = {.count = 0};
    double *jac = take(&b, args[0], 0, 2, 6, -1);
    if (!jac) Py_RETURN_NONE;
    Py_ssize_t n = extent(&b, 0, 1);
    double *grav = take(&b, args[1], 0, 1, n, -1), *pose = take(&b, args[2], 0, 2, 4, 4);
    double *qd = take(&b, args[3], 0, 1, n, -1), *target = take(&b, args[4], 0, 2, 4, 4);
    double *tw = take(&b, args[5], 0, 1, 6, -1), *gains = take(&b, args[6], 0, 1, 12, -1);
    double *tau = take(&b, args[7], 1, 1, n, -1), *err = take(&b, args[8], 1, 1, 6, -1);
    if (!grav || !pose || !qd || !target || !tw || !gains || !tau || !err) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    pose_pd_core(jac, grav, pose, qd, target, tw, gains, n, tau, err);
    release_all(&b);
    Py_RETURN_TRUE;
}

/* --- N arms: one leader, N − 1 followers on the simplex shares ------------------------ */

#define MAX_ARMS 8

/* Take one buffer per item of a tuple of N arrays; returns 0 on a layout mismatch. */
static int take_each(Buffers *b, PyObject *tuple, Py_ssize_t count, int writable, int ndim,
                     Py_ssize_t d0, const Py_ssize_t *d1, double **out) {
    if (!PyTuple_Check(tuple) || PyTuple_GET_SIZE(tuple) != count) return 0;
    for (Py_ssize_t k = 0; k < count; k++) {
        out[k] = take(b, PyTuple_GET_ITEM(tuple, k), writable, ndim, d0 < 0 ? d1[k] : d0,
                      d1 == NULL ? -1 : d1[k]);
        if (!out[k]) return 0;
    }
    return 1;
}

/* The wrist sensors of N arms as control.wrist.sensor_grasp reads them: each F_k, the
 * estimated load F̂_o = m̂ (g − a_ref) and the grasp points r_k from the estimated COM,
 * and (unless grasps is NULL) each gripper's pose (N, 4, 4).
 * prm (6): [m̂, a_ref (3), 1/k_s, 1/k_r]. */
static void prepare_core(Py_ssize_t count, double *const *pose, double *const *reading,
                         const double *com, const double *prm, double *wrenches,
                         double *load, double *offsets, double *grasps) {
    double grip_r[9], first_r[9], grip_p[MAX_ARMS][3];
    for (Py_ssize_t k = 0; k < count; k++) {
        const double *t = pose[k], *rd = reading[k];
        double rvec[3] = {-rd[3] * prm[5], -rd[4] * prm[5], -rd[5] * prm[5]}, rdef[9];
        rotation_exp3(rvec, rdef);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                grip_r[3 * i + j] = t[4 * i] * rdef[j] + t[4 * i + 1] * rdef[3 + j] +
                                    t[4 * i + 2] * rdef[6 + j];
        if (k == 0) memcpy(first_r, grip_r, sizeof grip_r);
        for (int i = 0; i < 3; i++) {
            double f = 0.0, n = 0.0;
            for (int j = 0; j < 3; j++) {
                f -= grip_r[3 * i + j] * rd[j];
                n -= grip_r[3 * i + j] * rd[3 + j];
            }
            wrenches[6 * k + i] = f;
            wrenches[6 * k + 3 + i] = n;
            grip_p[k][i] = t[4 * i + 3] + f * prm[4];
        }
        if (grasps) { /* the gripper's pose (4×4), as sensor_grasp returns it */
            double *g = grasps + 16 * k;
            for (int i = 0; i < 3; i++) {
                for (int j = 0; j < 3; j++) g[4 * i + j] = grip_r[3 * i + j];
                g[4 * i + 3] = grip_p[k][i];
            }
            g[12] = g[13] = g[14] = 0.0, g[15] = 1.0;
        }
    }
    double com_world[3];
    for (int i = 0; i < 3; i++)
        com_world[i] = first_r[3 * i] * com[0] + first_r[3 * i + 1] * com[1] +
                       first_r[3 * i + 2] * com[2] + grip_p[0][i];
    const double gravity[3] = {0.0, 0.0, -9.81};
    for (int i = 0; i < 3; i++) {
        load[i] = prm[0] * (gravity[i] - prm[1 + i]);
        load[3 + i] = 0.0;
    }
    for (Py_ssize_t k = 0; k < count; k++)
        for (int i = 0; i < 3; i++) offsets[3 * k + i] = grip_p[k][i] - com_world[i];
}

/* team_prepare(poses (N × (4,4)), readings (N × (6,)), com_leader (3), params (6),
 *              out wrenches (N,6), out load (6), out offsets (N,3)) -> True or None.
 * The wrist sensors of N arms as control.wrist.sensor_grasp reads them. */
static PyObject *team_prepare(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "team_prepare takes 7 arguments");
        return NULL;
    }
    Py_ssize_t count = PyTuple_Check(args[0]) ? PyTuple_GET_SIZE(args[0]) : 0;
    if (count < 2 || count > MAX_ARMS) Py_RETURN_NONE;
    Buffers b = {.count = 0};
    double *pose[MAX_ARMS], *reading[MAX_ARMS];
    static const Py_ssize_t fours[MAX_ARMS] = {4, 4, 4, 4, 4, 4, 4, 4};
    int ok = take_each(&b, args[0], count, 0, 2, 4, fours, pose) &&
             take_each(&b, args[1], count, 0, 1, 6, NULL, reading);
    double *com = ok ? take(&b, args[2], 0, 1, 3, -1) : NULL;
    double *prm = ok ? take(&b, args[3], 0, 1, 6, -1) : NULL;
    double *wrenches = ok ? take(&b, args[4], 1, 2, count, 6) : NULL;
    double *load = ok ? take(&b, args[5], 1, 1, 6, -1) : NULL;
    double *offsets = ok ? take(&b, args[6], 1, 2, count, 3) : NULL;
    if (!ok || !com || !prm || !wrenches || !load || !offsets) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    prepare_core(count, pose, reading, com, prm, wrenches, load, offsets, NULL);
    release_all(&b);
    Py_RETURN_TRUE;
}

/* For N arms of sizes[k] ≤ 64 joints: moved_k = W_k⁻¹ F_o = [f; n − r_k × f],
 * a_k = J_kᵀ moved_k, α_k = a_kᵀa_k, β_k = a_kᵀB_k: the curvatures and slopes of
 * E(θ) = Σ_k |B_k − θ_k a_k|² (load.shares.simplex_shares). */
static void terms_core(Py_ssize_t count, double *const *jac, double *const *bias,
                       const Py_ssize_t *sizes, const double *load, const double *off,
                       double *moved, double *alpha, double *beta) {
    for (Py_ssize_t k = 0; k < count; k++) {
        double tmp[3], a[64], *m = moved + 6 * k;
        cross3c(off + 3 * k, load, tmp);
        for (int i = 0; i < 3; i++) m[i] = load[i], m[3 + i] = load[3 + i] - tmp[i];
        jt_times(jac[k], (int)sizes[k], m, a);
        double aa = 0.0, ab = 0.0;
        for (Py_ssize_t i = 0; i < sizes[k]; i++) aa += a[i] * a[i], ab += a[i] * bias[k][i];
        alpha[k] = aa;
        beta[k] = ab;
    }
}

/* x^T M x for an n×n row-major M. */
static double quadratic(const double *m, const double *x, Py_ssize_t n) {
    double total = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double s = 0.0;
        for (Py_ssize_t j = 0; j < n; j++) s += m[i * n + j] * x[j];
        total += x[i] * s;
    }
    return total;
}

/* The carry's step after the shares θ_k (θ*, 1 − θ* for two arms; the simplex optimum for
 * N), as the NumPy paths CarryController._carry and _carry_team:
 *   F_d,k = θ_k W_k⁻¹ F_o + F_i,k (eq 31 with eq 29; F_i for two arms, −W_2⁻¹W_1F_i for
 *   arm 2, none for N > 2), E(θ) = Σ|B_k − J_kᵀF_d,k|² and at θ_k = 1/N (eqs 32–33), the
 *   leader's eq 3 with its feed-forward on its grasp target less its sensor's deflection,
 *   each follower's eq 4, and V of eq 14 with the object.
 * extra (N×6, or NULL): added to each F_d,k of the split into held (N×6), the wrench each
 * arm is asked to hold (the blend of the phase switch, CarryController._blend_offset): the
 * laws, V and the force error take held; desired and the energies the split.
 * prm (22): [kp (6), kv (6), ks_inv (6), kf, 1/k_s, 1/k_r, m̂]; ref (15): [the leader's
 * grasp target position (3), its velocity (3), the leader's grasp rotation, world (9),
 * its angular velocity (3)]; out (5): [E(θ), E(1/N), V, |e1 position|, the worst follower force error]. */
static void law_core(Py_ssize_t count, const double *shares, double *const *jac,
                     double *const *bias, double *const *grav, double *const *mass,
                     double *const *qd, const Py_ssize_t *n, const double *pose1,
                     const double *wr, const double *load, const double *off,
                     const double *fi, const double *prm, const double *ref,
                     const double *extra, double *const *tau, double *desired, double *held,
                     double *out) {
    const double *kp = prm, *kv = prm + 6, *ks_inv = prm + 12;
    double kf = prm[18], ks_lin_inv = prm[19], kr_inv = prm[20], obj_mass = prm[21];
    /* eq 31 with eq 29: the internal wrenches (two arms: F_i and −W_2⁻¹ W_1 F_i) */
    double internal[MAX_ARMS][6] = {{0.0}}, tmp[3], dr[3];
    if (count == 2) {
        for (int i = 0; i < 3; i++) dr[i] = off[i] - off[3 + i];
        cross3c(dr, fi, tmp);
        for (int i = 0; i < 6; i++) internal[0][i] = fi[i];
        for (int i = 0; i < 3; i++) internal[1][i] = -fi[i], internal[1][3 + i] = -(fi[3 + i] + tmp[i]);
    }
    double energy = 0.0, energy_even = 0.0, even = 1.0 / (double)count;
    for (Py_ssize_t k = 0; k < count; k++) {
        double moved[6], a[64], c[64];
        cross3c(off + 3 * k, load, tmp); /* W_k⁻¹ F_o: the load at grasp k */
        for (int i = 0; i < 3; i++) moved[i] = load[i], moved[3 + i] = load[3 + i] - tmp[i];
        for (int i = 0; i < 6; i++) {
            desired[6 * k + i] = shares[k] * moved[i] + internal[k][i];
            held[6 * k + i] = desired[6 * k + i] + (extra ? extra[6 * k + i] : 0.0);
        }
        jt_times(jac[k], (int)n[k], moved, a);
        jt_times(jac[k], (int)n[k], internal[k], c);
        for (Py_ssize_t i = 0; i < n[k]; i++) {
            double base = bias[k][i] - c[i], t = base - shares[k] * a[i], e = base - even * a[i];
            energy += t * t, energy_even += e * e;
        }
    }
    /* the leader: eq 3 on its grasp target less its sensor's deflection under F_d,1 */
    double target[3], rvec[3], rdef[9], rt[9], rel[9], e1[6], twist[6], u[6];
    for (int i = 0; i < 3; i++) {
        target[i] = ref[i] - held[i] * ks_lin_inv;
        rvec[i] = -held[3 + i] * kr_inv;
    }
    rotation_exp3(rvec, rdef);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            rt[3 * i + j] = rdef[3 * i] * ref[6 + j] + rdef[3 * i + 1] * ref[9 + j] +
                            rdef[3 * i + 2] * ref[12 + j];
    for (int i = 0; i < 3; i++) /* R_t R1ᵀ */
        for (int j = 0; j < 3; j++)
            rel[3 * i + j] = rt[3 * i] * pose1[4 * j] + rt[3 * i + 1] * pose1[4 * j + 1] +
                             rt[3 * i + 2] * pose1[4 * j + 2];
    for (int i = 0; i < 3; i++) e1[i] = target[i] - pose1[4 * i + 3];
    rotation_log3(rel, e1 + 3);
    for (int r = 0; r < 6; r++) {
        double s = 0.0;
        for (Py_ssize_t i = 0; i < n[0]; i++) s += jac[0][r * n[0] + i] * qd[0][i];
        twist[r] = s;
    }
    for (int i = 0; i < 6; i++)
        u[i] = kp[i] * e1[i] - kv[i] * (twist[i] - (i < 3 ? ref[3 + i] : ref[12 + i])) - held[i];
    jt_times(jac[0], (int)n[0], u, tau[0]);
    for (Py_ssize_t i = 0; i < n[0]; i++) tau[0][i] += grav[0][i];
    /* the followers: eq 4 on their own sensors */
    double worst = 0.0, springs = 0.0, kinetic_followers = 0.0;
    for (Py_ssize_t k = 1; k < count; k++) {
        double ferr = 0.0;
        for (int i = 0; i < 6; i++) {
            double e = wr[6 * k + i] - held[6 * k + i];
            u[i] = kf * e - held[6 * k + i];
            if (i < 3) ferr += e * e;
        }
        if (sqrt(ferr) > worst) worst = sqrt(ferr);
        jt_times(jac[k], (int)n[k], u, tau[k]);
        for (Py_ssize_t i = 0; i < n[k]; i++) tau[k][i] += grav[k][i];
        kinetic_followers += quadratic(mass[k], qd[k], n[k]);
    }
    /* V of eq 14 with the object */
    double pot = 0.0, perr = 0.0;
    for (int i = 0; i < 6; i++) {
        pot += kp[i] * e1[i] * e1[i];
        if (i < 3) perr += e1[i] * e1[i];
    }
    for (Py_ssize_t k = 0; k < count; k++)
        for (int i = 0; i < 6; i++) {
            double e = wr[6 * k + i] - held[6 * k + i];
            springs += e * e * ks_inv[i];
        }
    double v2 = twist[0] * twist[0] + twist[1] * twist[1] + twist[2] * twist[2];
    out[0] = energy;
    out[1] = energy_even;
    out[2] = 0.5 * (quadratic(mass[0], qd[0], n[0]) + pot + kinetic_followers / (1.0 + kf) +
                    springs + obj_mass * v2);
    out[3] = sqrt(perr);
    out[4] = worst;
}

