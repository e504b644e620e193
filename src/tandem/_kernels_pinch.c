/* The constrained split of two arms holding one object by friction pads
 * (tandem.control.carry_split.CarrySplit): the QP in y = F_1 − P_1,
 *   minimise ½ yᵀHy + gᵀy subject to lower ≤ A y ≤ upper,
 * with τ = c − G y (G = [J_1ᵀ; −J_2ᵀ M], M = W_2⁻¹W_1, P_k = ½ W_k⁻¹ F_o, F_2 = P_2 − M y),
 * H = GᵀG + w I (the torques' energy and w |y|², the internal wrench's), g = −Gᵀc, and A = [G; R_1; −R_2 M] (the torque limits, then each grasp's
 * friction rows R_k), as CarrySplit._matrices builds it in NumPy.
 *
 * pinch_split builds the QP into the caller's arrays and tries the active set of the
 * previous step: it solves the KKT system of that set and accepts y when every row holds
 * and every multiplier has its sign (then y is the optimum: the QP is strictly convex).
 * Otherwise the caller solves the QP it was given (DAQP) and passes the new active set
 * next time. */

#define PINCH_MAX_ROWS 256
#define PINCH_MAX_JOINTS 64

/* Solve the square system (size ≤ 12) in place by Gaussian elimination with partial
 * pivoting: a (size × size, row-major) and b (size) are overwritten, x = the solution.
 * Returns 0 for a pivot below 1e-12 times the largest entry (singular). */
static int pinch_solve(double *a, double *b, int size) {
    double peak = 0.0;
    for (int i = 0; i < size * size; i++) peak = fabs(a[i]) > peak ? fabs(a[i]) : peak;
    if (!(peak > 0.0)) return 0;
    for (int col = 0; col < size; col++) {
        int best = col;
        for (int r = col + 1; r < size; r++)
            if (fabs(a[r * size + col]) > fabs(a[best * size + col])) best = r;
        if (!(fabs(a[best * size + col]) > 1e-12 * peak)) return 0;
        if (best != col) {
            for (int j = 0; j < size; j++) {
                double t = a[col * size + j];
                a[col * size + j] = a[best * size + j], a[best * size + j] = t;
            }
            double t = b[col];
            b[col] = b[best], b[best] = t;
        }
        for (int r = col + 1; r < size; r++) {
            double f = a[r * size + col] / a[col * size + col];
            if (f == 0.0) continue;
            for (int j = col; j < size; j++) a[r * size + j] -= f * a[col * size + j];
            b[r] -= f * b[col];
        }
    }
    for (int r = size - 1; r >= 0; r--) {
        double s = b[r];
        for (int j = r + 1; j < size; j++) s -= a[r * size + j] * b[j];
        b[r] = s / a[r * size + r];
    }
    return 1;
}

/* The QP's arrays for two arms of n[0], n[1] joints (written: A (m × 6), lower, upper (m),
 * c (n_1 + n_2), G ((n_1 + n_2) × 6), P (2 × 6), H (6 × 6), g (6)), then the previous
 * active set's KKT point: 1 when it is the optimum (out: F* (2 × 6), Σ|τ|², y), else 0. */
static int pinch_core(double *const *bias, double *const *jac, const Py_ssize_t *n,
                      const double *load, const double *off, const double *rows,
                      Py_ssize_t friction, const double *bounds, const double *limits,
                      const double *active, double weight, double *A, double *lower,
                      double *upper, double *c, double *G, double *P, double *H, double *g,
                      double *out) {
    Py_ssize_t joints = n[0] + n[1], per = friction / 2, m = joints + friction;
    /* P_k = ½ W_k⁻¹ F_o; M's lower-left block [d]×, d = r_1 − r_2 */
    double tmp[3], d[3], M[36] = {0};
    for (int k = 0; k < 2; k++) {
        cross3c(off + 3 * k, load, tmp);
        for (int i = 0; i < 3; i++) P[6 * k + i] = 0.5 * load[i], P[6 * k + 3 + i] = 0.5 * (load[3 + i] - tmp[i]);
    }
    for (int i = 0; i < 3; i++) d[i] = off[i] - off[3 + i];
    for (int i = 0; i < 6; i++) M[7 * i] = 1.0;
    M[6 * 3 + 1] = -d[2], M[6 * 3 + 2] = d[1], M[6 * 4 + 0] = d[2];
    M[6 * 4 + 2] = -d[0], M[6 * 5 + 0] = -d[1], M[6 * 5 + 1] = d[0];
    /* G, c: τ = c − G y */
    for (Py_ssize_t i = 0; i < n[0]; i++) {
        double s = bias[0][i];
        for (int r = 0; r < 6; r++) G[6 * i + r] = jac[0][r * n[0] + i], s -= jac[0][r * n[0] + i] * P[r];
        c[i] = s;
    }
    for (Py_ssize_t i = 0; i < n[1]; i++) {
        double s = bias[1][i], *row = G + 6 * (n[0] + i);
        for (int col = 0; col < 6; col++) {
            double v = 0.0;
            for (int r = 0; r < 6; r++) v += jac[1][r * n[1] + i] * M[6 * r + col];
            row[col] = -v;
        }
        for (int r = 0; r < 6; r++) s -= jac[1][r * n[1] + i] * P[6 + r];
        c[n[0] + i] = s;
    }
    /* A and its bounds */
    for (Py_ssize_t i = 0; i < joints; i++) {
        memcpy(A + 6 * i, G + 6 * i, 6 * sizeof(double));
        lower[i] = c[i] - limits[i], upper[i] = c[i] + limits[i];
    }
    for (Py_ssize_t j = 0; j < friction; j++) {
        const double *src = rows + 6 * j, *p = P + (j < per ? 0 : 6);
        double *dst = A + 6 * (joints + j), moved = 0.0;
        for (int col = 0; col < 6; col++) moved += src[col] * p[col];
        if (j < per) {
            memcpy(dst, src, 6 * sizeof(double));
        } else {
            for (int col = 0; col < 6; col++) {
                double v = 0.0;
                for (int r = 0; r < 6; r++) v += src[r] * M[6 * r + col];
                dst[col] = -v;
            }
        }
        lower[joints + j] = bounds[j] - moved, upper[joints + j] = bounds[friction + j] - moved;
    }
    /* H = GᵀG + w I (w: the internal wrench's weight), g = −Gᵀc */
    for (int i = 0; i < 6; i++) {
        double s = 0.0;
        for (Py_ssize_t r = 0; r < joints; r++) s -= G[6 * r + i] * c[r];
        g[i] = s;
        for (int j = i; j < 6; j++) {
            double h = 0.0;
            for (Py_ssize_t r = 0; r < joints; r++) h += G[6 * r + i] * G[6 * r + j];
            H[6 * i + j] = H[6 * j + i] = h + (i == j ? weight : 0.0);
        }
    }
    /* the previous active set's KKT system [H Aₛᵀ; Aₛ 0] [y; λ] = [−g; bₛ] */
    int set[6], count = 0, ok = 1;
    for (Py_ssize_t i = 0; i < m && ok; i++)
        if (active[i] != 0.0) {
            if (count == 6) ok = 0;
            else set[count++] = (int)i;
        }
    double kkt[144], rhs[12];
    int size = 6 + count;
    if (ok) {
        memset(kkt, 0, sizeof(kkt));
        for (int i = 0; i < 6; i++) {
            rhs[i] = -g[i];
            for (int j = 0; j < 6; j++) kkt[size * i + j] = H[6 * i + j];
        }
        for (int a = 0; a < count; a++) {
            int i = set[a];
            for (int j = 0; j < 6; j++) kkt[size * (6 + a) + j] = kkt[size * j + 6 + a] = A[6 * i + j];
            rhs[6 + a] = active[i] > 0.0 ? upper[i] : lower[i];
        }
        ok = pinch_solve(kkt, rhs, size);
    }
    for (int a = 0; ok && a < count; a++) { /* λ ≥ 0 at an upper bound, ≤ 0 at a lower one */
        double lam = rhs[6 + a] * (active[set[a]] > 0.0 ? 1.0 : -1.0);
        if (!(lam >= -1e-9 * (1.0 + fabs(rhs[6 + a])))) ok = 0;
    }
    for (Py_ssize_t i = 0; ok && i < m; i++) { /* every row holds */
        double v = 0.0;
        for (int j = 0; j < 6; j++) v += A[6 * i + j] * rhs[j];
        if (!(v <= upper[i] + 1e-9 * (1.0 + fabs(upper[i])) &&
              v >= lower[i] - 1e-9 * (1.0 + fabs(lower[i]))))
            ok = 0;
    }
    if (ok) { /* F_1 = P_1 + y, F_2 = P_2 − M y, and Σ|τ|² */
        const double *y = rhs;
        for (int i = 0; i < 6; i++) {
            double my = 0.0;
            for (int j = 0; j < 6; j++) my += M[6 * i + j] * y[j];
            out[i] = P[i] + y[i], out[6 + i] = P[6 + i] - my;
        }
        double energy = 0.0;
        for (Py_ssize_t r = 0; r < joints; r++) {
            double t = c[r];
            for (int j = 0; j < 6; j++) t -= G[6 * r + j] * y[j];
            energy += t * t;
        }
        out[12] = energy;
        memcpy(out + 13, y, 6 * sizeof(double));
        ok = isfinite(energy);
    }
    return ok;
}

/* Take the QP's arrays, args[0..12]: rows (2r, 6), bounds (2, 2r), limits (n_1 + n_2),
 * active (m), then, written: A (m, 6), lower (m), upper (m), c (n_1 + n_2),
 * G (n_1 + n_2, 6), P (2, 6), H (6, 6), g (6), out (19); m = n_1 + n_2 + 2r. Returns 0 on
 * a layout that does not fit. */
static int pinch_take(Buffers *b, PyObject *const *args, const Py_ssize_t *n, double **p,
                      Py_ssize_t *friction) {
    Py_ssize_t joints = n[0] + n[1];
    p[0] = take(b, args[0], 0, 2, -1, 6);
    *friction = p[0] ? extent(b, b->count - 1, 0) : 0;
    Py_ssize_t m = joints + *friction;
    if (!p[0] || *friction % 2 != 0 || m > PINCH_MAX_ROWS) return 0;
    const int ndim[12] = {2, 1, 1, 2, 1, 1, 1, 2, 2, 2, 1, 1};
    const Py_ssize_t d0[12] = {2, joints, m, m, m, m, joints, joints, 2, 6, 6, 19};
    const Py_ssize_t d1[12] = {*friction, -1, -1, 6, -1, -1, -1, 6, 6, 6, -1, -1};
    for (int i = 0; i < 12; i++) {
        p[1 + i] = take(b, args[1 + i], i >= 3, ndim[i], d0[i], d1[i]);
        if (!p[1 + i]) return 0;
    }
    return 1;
}

/* pinch_split(biases (2-tuple of (n_k,)), jacobians (2-tuple of (6, n_k)), load (6),
 *             offsets (2, 3), then pinch_take's 13 arrays, the weight w of the internal
 *             wrench)
 * True: the active set gave the optimum (out written); False: it did not (the QP's arrays
 * are written: solve it); None: an argument of another layout. */
static PyObject *pinch_split(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 18) {
        PyErr_SetString(PyExc_TypeError, "pinch_split takes 18 arguments");
        return NULL;
    }
    if (!PyTuple_Check(args[0]) || PyTuple_GET_SIZE(args[0]) != 2 || !PyTuple_Check(args[1]) ||
        PyTuple_GET_SIZE(args[1]) != 2)
        Py_RETURN_NONE;
    Buffers b = {.count = 0};
    double *bias[2], *jac[2], *p[13];
    Py_ssize_t n[2], friction;
    for (int k = 0; k < 2; k++) {
        bias[k] = take(&b, PyTuple_GET_ITEM(args[0], k), 0, 1, -1, -1);
        n[k] = bias[k] ? extent(&b, b.count - 1, 0) : 0;
        jac[k] = bias[k] ? take(&b, PyTuple_GET_ITEM(args[1], k), 0, 2, 6, n[k]) : NULL;
        if (!jac[k] || n[k] < 1 || n[k] > PINCH_MAX_JOINTS) {
            release_all(&b);
            Py_RETURN_NONE;
        }
    }
    double *load = take(&b, args[2], 0, 1, 6, -1);
    double *off = load ? take(&b, args[3], 0, 2, 2, 3) : NULL;
    if (!off || !pinch_take(&b, args + 4, n, p, &friction)) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    double weight = PyFloat_AsDouble(args[17]);
    if (weight == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        release_all(&b);
        Py_RETURN_NONE;
    }
    int ok = pinch_core(bias, jac, n, load, off, p[0], friction, p[1], p[2], p[3], weight, p[4],
                        p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12]);
    release_all(&b);
    if (ok) Py_RETURN_TRUE;
    Py_RETURN_FALSE;
}

/* The arguments pinch_step and pinch_carry share: (params, t, qs, qds, readings, load (6),
 * offsets (2, 3) [written], pinch_take's 13 arrays, w) taken into b, tm, load, off, p,
 * friction, t and w. 0 where any does not parse (the caller returns None). */
static int pinch_step_args(Buffers *b, PyObject *const *args, Team *tm, double *t,
                           double *weight, double **load, double **off, double **p,
                           Py_ssize_t *friction) {
    *t = PyFloat_AsDouble(args[1]), *weight = PyFloat_AsDouble(args[20]);
    if ((*t == -1.0 || *weight == -1.0) && PyErr_Occurred()) {
        PyErr_Clear();
        return 0;
    }
    PyObject *const state[3] = {args[2], args[3], args[4]};
    if (!team_take(b, args[0], state, tm)) return 0;
    *load = take(b, args[5], 1, 1, 6, -1);
    *off = *load ? take(b, args[6], 1, 2, 2, 3) : NULL;
    return *off != NULL && pinch_take(b, args + 7, tm->n, p, friction);
}

/* pinch_split at a team's state at t (its terms in, team_terms): the load F̂_o = m̂ (g −
 * a_ref) and the grasp points as carry_step computes them (written into load, off), then
 * pinch_core on them. 1: the active set gave the optimum. */
static int pinch_at_step(Team *tm, double t, double *load, double *off, double *const *p,
                         Py_ssize_t friction, double weight) {
    const double *prm = tm->prm;
    double position[3], velocity[3], accel[3], prep[6], wrenches[12];
    path_at(prm + STEP_FIXED, tm->segments, t, position, velocity, accel);
    prep[0] = prm[23], prep[1] = accel[0], prep[2] = accel[1], prep[3] = accel[2];
    prep[4] = prm[21], prep[5] = prm[22];
    prepare_core(2, tm->pose, tm->reading, prm + 24, prep, wrenches, load, off, NULL);
    return pinch_core(tm->bias, tm->jac, tm->n, load, off, p[0], friction, p[1], p[2], p[3],
                      weight, p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12]);
}

/* pinch_step(params, t, qs, qds, readings (as carry_step's), load (6), offsets (2, 3)
 *            [written], then pinch_take's 13 arrays, w): pinch_split at the step's own state,
 * the arms' terms, the load F̂_o = m̂ (g − a_ref) and the grasp points computed as
 * carry_step computes them. True, False or None as pinch_split. */
static PyObject *pinch_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 21) {
        PyErr_SetString(PyExc_TypeError, "pinch_step takes 21 arguments");
        return NULL;
    }
    Buffers b = {.count = 0};
    Team tm;
    double t, weight, *load = NULL, *off = NULL, *p[13];
    Py_ssize_t friction;
    if (!pinch_step_args(&b, args, &tm, &t, &weight, &load, &off, p, &friction) ||
        tm.count != 2 || tm.n[0] > PINCH_MAX_JOINTS || tm.n[1] > PINCH_MAX_JOINTS) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    int ok = pinch_at_step(&tm, t, load, off, p, friction, weight);
    release_all(&b);
    if (ok) Py_RETURN_TRUE;
    Py_RETURN_FALSE;
}

#define PINCH_MAX_PARAMS 16384
static double pinch_params[PINCH_MAX_PARAMS]; /* carry_step's parameters with the split set */

/* Whether a team's layout fits the constrained split's arrays (two arms, bounded sizes). */
static int pinch_fits(const Team *tm) {
    return tm->count == 2 && tm->size <= PINCH_MAX_PARAMS && tm->n[0] <= PINCH_MAX_JOINTS &&
           tm->n[1] <= PINCH_MAX_JOINTS;
}

/* The constrained carry step of a team whose terms are in (team_terms): pinch_core at the
 * step's load and grasp points (written into load, off), then, when the active set gave
 * the optimum, carry_core on a copy of the parameters with θ = ½ and F_i = y
 * (CarryStep.set_split's) into carry_out (carry_step's layout), energy_even the even
 * split's with the plan's F_i. p: pinch_take's 13 arrays. Returns 1 done, 0 the active set
 * did not hold (the QP's arrays are written: the caller solves it), −1 carry_core
 * declined. Also the MuJoCo loop's C path's carry step (_kernels_loop.c). */
static int pinch_carry_core(Team *tm, double t, double *load, double *off, double *const *p,
                            Py_ssize_t friction, double weight, double *carry_out) {
    const double *prm = tm->prm;
    if (!pinch_at_step(tm, t, load, off, p, friction, weight)) return 0;
    memcpy(pinch_params, prm, (size_t)tm->size * sizeof(double));
    memcpy(pinch_params + 27, p[12] + 13, 6 * sizeof(double)); /* F_i = y */
    Team given = *tm;
    given.prm = pinch_params;
    given.tracking = pinch_params + (tm->tracking - prm);
    pinch_params[(tm->tracking - prm) + 5] = 1.0; /* θ = ½ with that F_i */
    if (!carry_core(&given, t, carry_out)) return -1;
    /* E(½) of eqs 32–33 with the plan's F_i (prm + 27), not the split's */
    const double *c = p[7], *G = p[8], *fi = prm + 27;
    double even = 0.0;
    for (Py_ssize_t r = 0; r < tm->n[0] + tm->n[1]; r++) {
        double v = c[r];
        for (int j = 0; j < 6; j++) v -= G[6 * r + j] * fi[j];
        even += v * v;
    }
    carry_out[tm->total + 16 * 2 + 6 + 1] = even; /* scalars[1]: carry_step's layout */
    return 1;
}

/* pinch_carry(params, t, qs, qds, readings, load, offsets, pinch_take's 13 arrays, w,
 *             carry_out): pinch_carry_core, its terms computed once. True: both done;
 * False: the active set did not hold (the QP's arrays are written: solve it, then call
 * carry_step); None: a layout that does not fit, or carry_core declined. */
static PyObject *pinch_carry(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 22) {
        PyErr_SetString(PyExc_TypeError, "pinch_carry takes 22 arguments");
        return NULL;
    }
    Buffers b = {.count = 0};
    Team tm;
    double t, weight, *load = NULL, *off = NULL, *carry_out = NULL, *p[13];
    Py_ssize_t friction;
    if (pinch_step_args(&b, args, &tm, &t, &weight, &load, &off, p, &friction) &&
        pinch_fits(&tm))
        carry_out = take(&b, args[21], 1, 1, carry_out_size(&tm), -1);
    if (!carry_out) {
        release_all(&b);
        Py_RETURN_NONE;
    }
    int done = pinch_carry_core(&tm, t, load, off, p, friction, weight, carry_out);
    release_all(&b);
    if (done == 0) Py_RETURN_FALSE;
    if (done < 0) Py_RETURN_NONE;
    Py_RETURN_TRUE;
}
