/*
 * tandem._kernels, part: the two-arm carry controller (tandem.control.carry).
 * Not compiled on its own: _kernels.c includes it (one translation unit, so the buffer
 * helpers stay static). See _kernels.c for the conventions.
 */
/* --- the two-arm carry controller (tandem.control.carry) ------------------------------ */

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

/* carry_prepare(pose1 (4,4), pose2 (4,4), reading1 (6), reading2 (6), com_leader (3),
 *               params (6): [mass, ax, ay, az, 1/k_s, 1/k_r],
 *               out wrenches (2,6), out load (6), out offsets (2,3)) -> True or None.
 * As control.carry.sensor_grasp: the gripper's frame R_k = R_ee,k exp(−n_read,k / k_r),
 * F_k = −blockdiag(R_k, R_k) reading_k at the gripper p_k = p_ee,k + f_k / k_s; then
 * F̂_o = [m̂ (g − a); 0] and r_k = p_k − (R_1 ĉ + p_1). */
static PyObject *carry_prepare(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "carry_prepare takes 9 arguments");
        return NULL;
    }
    Buffers b = {.count = 0};
    double *pose[2], *reading[2];
    pose[0] = take(&b, args[0], 0, 2, 4, 4);
    pose[1] = take(&b, args[1], 0, 2, 4, 4);
    reading[0] = take(&b, args[2], 0, 1, 6, -1);
    reading[1] = take(&b, args[3], 0, 1, 6, -1);
    double *com = take(&b, args[4], 0, 1, 3, -1);
    double *prm = take(&b, args[5], 0, 1, 6, -1);
    double *wrenches = take(&b, args[6], 1, 2, 2, 6);
    double *load = take(&b, args[7], 1, 1, 6, -1);
    double *offsets = take(&b, args[8], 1, 2, 2, 3);
    if (!pose[0] || !pose[1] || !reading[0] || !reading[1] || !com || !prm || !wrenches ||
        !load || !offsets) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    double grip_r[2][9], grip_p[2][3];
    for (int k = 0; k < 2; k++) {
        const double *t = pose[k], *rd = reading[k];
        double rvec[3] = {-rd[3] * prm[5], -rd[4] * prm[5], -rd[5] * prm[5]}, rdef[9];
        rotation_exp3(rvec, rdef);
        double *r = grip_r[k];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                r[3 * i + j] = t[4 * i] * rdef[j] + t[4 * i + 1] * rdef[3 + j] +
                               t[4 * i + 2] * rdef[6 + j];
        for (int i = 0; i < 3; i++) {
            double f = 0.0, n = 0.0;
            for (int j = 0; j < 3; j++) {
                f -= r[3 * i + j] * rd[j];
                n -= r[3 * i + j] * rd[3 + j];
            }
            wrenches[6 * k + i] = f;
            wrenches[6 * k + 3 + i] = n;
            grip_p[k][i] = t[4 * i + 3] + f * prm[4];
        }
    }
    double com_world[3];
    for (int i = 0; i < 3; i++)
        com_world[i] = grip_r[0][3 * i] * com[0] + grip_r[0][3 * i + 1] * com[1] +
                       grip_r[0][3 * i + 2] * com[2] + grip_p[0][i];
    const double gravity[3] = {0.0, 0.0, -9.81};
    for (int i = 0; i < 3; i++) {
        load[i] = prm[0] * (gravity[i] - prm[1 + i]);
        load[3 + i] = 0.0;
        offsets[i] = grip_p[0][i] - com_world[i];
        offsets[3 + i] = grip_p[1][i] - com_world[i];
    }
    release_all(&b);
    Py_RETURN_TRUE;
}

/* carry_law(theta, J1 (6,n1), J2 (6,n2), b1, b2, g1, g2, D1 (n1,n1), D2 (n2,n2), qd1, qd2,
 *           pose1 (4,4), wrenches (2,6), load (6), offsets (2,3), internal (6),
 *           params (22): [kp (6), kv (6), ks_inv (6), kf, 1/k_s, 1/k_r, m̂],
 *           ref (15): [leader grasp target position (3), object velocity (3),
 *                      leader grasp rotation, world (9)],
 *           out tau1 (n1), out tau2 (n2), out desired (2,6), out scalars (5): [E(θ*),
 *           E(½), V, |e1 position|, |F_2 − F_d,2| force]) -> True or None.
 * The equations are those of tandem.control.carry.CarryController._carry_numpy. */
static PyObject *carry_law(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 22) {
        PyErr_SetString(PyExc_TypeError, "carry_law takes 22 arguments");
        return NULL;
    }
    double theta = PyFloat_AsDouble(args[0]);
    if (theta == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    Buffers b = {.count = 0};
    double *j1 = take(&b, args[1], 0, 2, 6, -1);
    double *j2 = take(&b, args[2], 0, 2, 6, -1);
    if (!j1 || !j2) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    Py_ssize_t n1 = extent(&b, 0, 1), n2 = extent(&b, 1, 1);
    if (n1 > 64 || n2 > 64) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    double *b1 = take(&b, args[3], 0, 1, n1, -1), *b2 = take(&b, args[4], 0, 1, n2, -1);
    double *g1 = take(&b, args[5], 0, 1, n1, -1), *g2 = take(&b, args[6], 0, 1, n2, -1);
    double *d1 = take(&b, args[7], 0, 2, n1, n1), *d2 = take(&b, args[8], 0, 2, n2, n2);
    double *qd1 = take(&b, args[9], 0, 1, n1, -1), *qd2 = take(&b, args[10], 0, 1, n2, -1);
    double *pose1 = take(&b, args[11], 0, 2, 4, 4);
    double *wr = take(&b, args[12], 0, 2, 2, 6);
    double *load = take(&b, args[13], 0, 1, 6, -1);
    double *off = take(&b, args[14], 0, 2, 2, 3);
    double *fi = take(&b, args[15], 0, 1, 6, -1);
    double *prm = take(&b, args[16], 0, 1, 22, -1);
    double *ref = take(&b, args[17], 0, 1, 15, -1);
    double *tau1 = take(&b, args[18], 1, 1, n1, -1), *tau2 = take(&b, args[19], 1, 1, n2, -1);
    double *desired = take(&b, args[20], 1, 2, 2, 6);
    double *out = take(&b, args[21], 1, 1, 5, -1);
    if (!b1 || !b2 || !g1 || !g2 || !d1 || !d2 || !qd1 || !qd2 || !pose1 || !wr || !load ||
        !off || !fi || !prm || !ref || !tau1 || !tau2 || !desired || !out) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    const double *kp = prm, *kv = prm + 6, *ks_inv = prm + 12;
    double kf = prm[18], ks_lin_inv = prm[19], kr_inv = prm[20], mass = prm[21];
    /* eq 31 with eq 29: the load moved to each grasp, and arm 2's internal wrench */
    double moved1[6], moved2[6], fi2[6], tmp[3], dr[3];
    cross3c(off, load, tmp);
    for (int i = 0; i < 3; i++) moved1[i] = load[i], moved1[3 + i] = load[3 + i] - tmp[i];
    cross3c(off + 3, load, tmp);
    for (int i = 0; i < 3; i++) moved2[i] = load[i], moved2[3 + i] = load[3 + i] - tmp[i];
    for (int i = 0; i < 3; i++) dr[i] = off[i] - off[3 + i];
    cross3c(dr, fi, tmp);
    for (int i = 0; i < 3; i++) fi2[i] = -fi[i], fi2[3 + i] = -(fi[3 + i] + tmp[i]);
    for (int i = 0; i < 6; i++) {
        desired[i] = theta * moved1[i] + fi[i];
        desired[6 + i] = (1.0 - theta) * moved2[i] + fi2[i];
    }
    /* eqs 32–33 at θ* and at ½ */
    double a1[64], c1[64], a2[64], c2[64];
    jt_times(j1, (int)n1, moved1, a1);
    jt_times(j1, (int)n1, fi, c1);
    jt_times(j2, (int)n2, moved2, a2);
    jt_times(j2, (int)n2, fi2, c2);
    double energy = 0.0, energy_even = 0.0;
    for (int i = 0; i < n1; i++) {
        double c = b1[i] - c1[i], t = c - theta * a1[i], e = c - 0.5 * a1[i];
        energy += t * t, energy_even += e * e;
    }
    for (int i = 0; i < n2; i++) {
        double c = b2[i] - c2[i], t = c - (1.0 - theta) * a2[i], e = c - 0.5 * a2[i];
        energy += t * t, energy_even += e * e;
    }
    /* the leader's target: the grasp target less its sensor's deflection under F_d,1 */
    double target[3], rvec[3], rdef[9], rt[9];
    for (int i = 0; i < 3; i++) {
        target[i] = ref[i] - desired[i] * ks_lin_inv;
        rvec[i] = -desired[3 + i] * kr_inv;
    }
    rotation_exp3(rvec, rdef);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            rt[3 * i + j] = rdef[3 * i] * ref[6 + j] + rdef[3 * i + 1] * ref[9 + j] +
                            rdef[3 * i + 2] * ref[12 + j];
    double rel[9], e1[6], twist[6], u1[6], u2[6];
    for (int i = 0; i < 3; i++) /* R_t R1ᵀ */
        for (int j = 0; j < 3; j++)
            rel[3 * i + j] = rt[3 * i] * pose1[4 * j] + rt[3 * i + 1] * pose1[4 * j + 1] +
                             rt[3 * i + 2] * pose1[4 * j + 2];
    for (int i = 0; i < 3; i++) e1[i] = target[i] - pose1[4 * i + 3];
    rotation_log3(rel, e1 + 3);
    for (int r = 0; r < 6; r++) {
        double s = 0.0;
        for (int i = 0; i < n1; i++) s += j1[r * n1 + i] * qd1[i];
        twist[r] = s;
    }
    for (int i = 0; i < 6; i++) {
        double v_ref = i < 3 ? ref[3 + i] : 0.0;
        u1[i] = kp[i] * e1[i] - kv[i] * (twist[i] - v_ref) - desired[i];
        u2[i] = kf * (wr[6 + i] - desired[6 + i]) - desired[6 + i];
    }
    jt_times(j1, (int)n1, u1, tau1);
    for (int i = 0; i < n1; i++) tau1[i] += g1[i];
    jt_times(j2, (int)n2, u2, tau2);
    for (int i = 0; i < n2; i++) tau2[i] += g2[i];
    /* V of eq 14 with the object */
    double k1 = 0.0, k2 = 0.0, pot = 0.0, springs = 0.0, ferr = 0.0, perr = 0.0;
    for (int i = 0; i < n1; i++) {
        double s = 0.0;
        for (int j = 0; j < n1; j++) s += d1[i * n1 + j] * qd1[j];
        k1 += qd1[i] * s;
    }
    for (int i = 0; i < n2; i++) {
        double s = 0.0;
        for (int j = 0; j < n2; j++) s += d2[i * n2 + j] * qd2[j];
        k2 += qd2[i] * s;
    }
    for (int i = 0; i < 6; i++) {
        double ea = wr[i] - desired[i], eb = wr[6 + i] - desired[6 + i];
        pot += kp[i] * e1[i] * e1[i];
        springs += (ea * ea + eb * eb) * ks_inv[i];
        if (i < 3) ferr += eb * eb, perr += e1[i] * e1[i];
    }
    double v2 = twist[0] * twist[0] + twist[1] * twist[1] + twist[2] * twist[2];
    out[0] = energy;
    out[1] = energy_even;
    out[2] = 0.5 * (k1 + pot + k2 / (1.0 + kf) + springs + mass * v2);
    out[3] = sqrt(perr);
    out[4] = sqrt(ferr);
    release_all(&b);
    Py_RETURN_TRUE;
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

/* team_prepare(poses (N × (4,4)), readings (N × (6,)), com_leader (3), params (6),
 *              out wrenches (N,6), out load (6), out offsets (N,3)) -> True or None.
 * carry_prepare for N arms (the same sensor model, control.wrist.sensor_grasp). */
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
    release_all(&b);
    Py_RETURN_TRUE;
}

/* team_terms(jacobians (N × (6,n_k)), biases (N × (n_k,)), load (6), offsets (N,3),
 *            out moved (N,6), out alpha (N), out beta (N)) -> True or None.
 * moved_k = W_k⁻¹ F_o = [f; n − r_k × f], a_k = J_kᵀ moved_k, α_k = a_kᵀa_k, β_k = a_kᵀB_k:
 * the curvatures and slopes of E(θ) = Σ_k |B_k − θ_k a_k|² (load.shares.simplex_shares). */
static PyObject *team_terms(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "team_terms takes 7 arguments");
        return NULL;
    }
    Py_ssize_t count = PyTuple_Check(args[0]) ? PyTuple_GET_SIZE(args[0]) : 0;
    if (count < 2 || count > MAX_ARMS) Py_RETURN_NONE;
    Buffers b = {.count = 0};
    double *jac[MAX_ARMS], *bias[MAX_ARMS];
    Py_ssize_t sizes[MAX_ARMS];
    int ok = take_each(&b, args[0], count, 0, 2, 6, NULL, jac);
    if (ok)
        for (Py_ssize_t k = 0; k < count; k++) {
            sizes[k] = extent(&b, (int)k, 1);
            if (sizes[k] > 64) ok = 0;
        }
    ok = ok && take_each(&b, args[1], count, 0, 1, -1, sizes, bias);
    double *load = ok ? take(&b, args[2], 0, 1, 6, -1) : NULL;
    double *off = ok ? take(&b, args[3], 0, 2, count, 3) : NULL;
    double *moved = ok ? take(&b, args[4], 1, 2, count, 6) : NULL;
    double *alpha = ok ? take(&b, args[5], 1, 1, count, -1) : NULL;
    double *beta = ok ? take(&b, args[6], 1, 1, count, -1) : NULL;
    if (!ok || !load || !off || !moved || !alpha || !beta) {
        release_all(&b);
        Py_RETURN_NONE;
    }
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
    release_all(&b);
    Py_RETURN_TRUE;
}

/* team_law(shares (N), jacobians, biases, gravities, masses, qds (N-tuples), pose1 (4,4),
 *          wrenches (N,6), moved (N,6), params (22), ref (15),
 *          out torques (N-tuple), out desired (N,6), out scalars (5)) -> True or None.
 * carry_law for N arms without an internal wrench: F_d,k = θ_k W_k⁻¹ F_o, the leader's
 * eq 3 with its feed-forward, each follower's eq 4, E(θ) and E(1/N), V, and the largest
 * follower force error; as control.carry.CarryController._carry_team. */
static PyObject *team_law(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 14) {
        PyErr_SetString(PyExc_TypeError, "team_law takes 14 arguments");
        return NULL;
    }
    Py_ssize_t count = PyTuple_Check(args[1]) ? PyTuple_GET_SIZE(args[1]) : 0;
    if (count < 2 || count > MAX_ARMS) Py_RETURN_NONE;
    Buffers b = {.count = 0};
    double *jac[MAX_ARMS], *bias[MAX_ARMS], *grav[MAX_ARMS], *mass[MAX_ARMS], *qd[MAX_ARMS],
        *tau[MAX_ARMS];
    Py_ssize_t n[MAX_ARMS];
    double *shares = take(&b, args[0], 0, 1, count, -1);
    int ok = shares != NULL && take_each(&b, args[1], count, 0, 2, 6, NULL, jac);
    if (ok)
        for (Py_ssize_t k = 0; k < count; k++) {
            n[k] = extent(&b, (int)(1 + k), 1);
            if (n[k] > 64) ok = 0;
        }
    ok = ok && take_each(&b, args[2], count, 0, 1, -1, n, bias) &&
         take_each(&b, args[3], count, 0, 1, -1, n, grav) &&
         take_each(&b, args[4], count, 0, 2, -1, n, mass) &&
         take_each(&b, args[5], count, 0, 1, -1, n, qd);
    double *pose1 = ok ? take(&b, args[6], 0, 2, 4, 4) : NULL;
    double *wr = ok ? take(&b, args[7], 0, 2, count, 6) : NULL;
    double *moved = ok ? take(&b, args[8], 0, 2, count, 6) : NULL;
    double *prm = ok ? take(&b, args[9], 0, 1, 22, -1) : NULL;
    double *ref = ok ? take(&b, args[10], 0, 1, 15, -1) : NULL;
    ok = ok && pose1 && wr && moved && prm && ref &&
         take_each(&b, args[11], count, 1, 1, -1, n, tau);
    double *desired = ok ? take(&b, args[12], 1, 2, count, 6) : NULL;
    double *out = ok ? take(&b, args[13], 1, 1, 5, -1) : NULL;
    if (!ok || !desired || !out) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    const double *kp = prm, *kv = prm + 6, *ks_inv = prm + 12;
    double kf = prm[18], ks_lin_inv = prm[19], kr_inv = prm[20], obj_mass = prm[21];
    double energy = 0.0, energy_even = 0.0, even = 1.0 / (double)count;
    for (Py_ssize_t k = 0; k < count; k++) {
        double a[64];
        for (int i = 0; i < 6; i++) desired[6 * k + i] = shares[k] * moved[6 * k + i];
        jt_times(jac[k], (int)n[k], moved + 6 * k, a);
        for (Py_ssize_t i = 0; i < n[k]; i++) {
            double t = bias[k][i] - shares[k] * a[i], e = bias[k][i] - even * a[i];
            energy += t * t, energy_even += e * e;
        }
    }
    /* the leader: eq 3 on its grasp target less its sensor's deflection under F_d,1 */
    double target[3], rvec[3], rdef[9], rt[9], rel[9], e1[6], twist[6], u[6];
    for (int i = 0; i < 3; i++) {
        target[i] = ref[i] - desired[i] * ks_lin_inv;
        rvec[i] = -desired[3 + i] * kr_inv;
    }
    rotation_exp3(rvec, rdef);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            rt[3 * i + j] = rdef[3 * i] * ref[6 + j] + rdef[3 * i + 1] * ref[9 + j] +
                            rdef[3 * i + 2] * ref[12 + j];
    for (int i = 0; i < 3; i++)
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
        u[i] = kp[i] * e1[i] - kv[i] * (twist[i] - (i < 3 ? ref[3 + i] : 0.0)) - desired[i];
    jt_times(jac[0], (int)n[0], u, tau[0]);
    for (Py_ssize_t i = 0; i < n[0]; i++) tau[0][i] += grav[0][i];
    /* the followers: eq 4 on their own sensors */
    double worst = 0.0, springs = 0.0, kinetic_followers = 0.0;
    for (Py_ssize_t k = 1; k < count; k++) {
        double ferr = 0.0;
        for (int i = 0; i < 6; i++) {
            double e = wr[6 * k + i] - desired[6 * k + i];
            u[i] = kf * e - desired[6 * k + i];
            if (i < 3) ferr += e * e;
        }
        if (sqrt(ferr) > worst) worst = sqrt(ferr);
        jt_times(jac[k], (int)n[k], u, tau[k]);
        for (Py_ssize_t i = 0; i < n[k]; i++) tau[k][i] += grav[k][i];
        for (Py_ssize_t i = 0; i < n[k]; i++) {
            double s = 0.0;
            for (Py_ssize_t j = 0; j < n[k]; j++) s += mass[k][i * n[k] + j] * qd[k][j];
            kinetic_followers += qd[k][i] * s;
        }
    }
    /* V of eq 14 with the object */
    double k1 = 0.0, pot = 0.0, perr = 0.0;
    for (Py_ssize_t i = 0; i < n[0]; i++) {
        double s = 0.0;
        for (Py_ssize_t j = 0; j < n[0]; j++) s += mass[0][i * n[0] + j] * qd[0][j];
        k1 += qd[0][i] * s;
    }
    for (int i = 0; i < 6; i++) {
        pot += kp[i] * e1[i] * e1[i];
        if (i < 3) perr += e1[i] * e1[i];
    }
    for (Py_ssize_t k = 0; k < count; k++)
        for (int i = 0; i < 6; i++) {
            double e = wr[6 * k + i] - desired[6 * k + i];
            springs += e * e * ks_inv[i];
        }
    double v2 = twist[0] * twist[0] + twist[1] * twist[1] + twist[2] * twist[2];
    out[0] = energy;
    out[1] = energy_even;
    out[2] = 0.5 * (k1 + pot + kinetic_followers / (1.0 + kf) + springs + obj_mass * v2);
    out[3] = sqrt(perr);
    out[4] = worst;
    release_all(&b);
    Py_RETURN_TRUE;
}
