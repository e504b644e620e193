/*
 * tandem._kernels, part: eq 37 for one pair and over a batch (tandem.load.theta), and
 * through _kernels_distribute.c the two-arm distribution QP (tandem.load.build).
 * Not compiled on its own: _kernels.c includes it (one translation unit, so the buffer
 * helpers stay static). See _kernels.c for the conventions.
 */
/* --- eq 37 ------------------------------------------------------------------------- */

/* Any float64 buffer of ndim dims and the given extents (-1: any), strided or not.
 * Returns 1 on success, 0 when it does not fit (no exception left set). */
static int get_strided(PyObject *obj, Py_buffer *view, int ndim, const Py_ssize_t *dims) {
    if (PyObject_GetBuffer(obj, view, PyBUF_STRIDES | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        return 0;
    }
    int ok = is_float64(view) && view->ndim == ndim;
    for (int i = 0; ok && i < ndim; i++) ok = dims[i] < 0 || view->shape[i] == dims[i];
    if (!ok) PyBuffer_Release(view);
    return ok;
}

/* One arm of eq 37 read through strides: J (6, n) at j, B (n,) at b. */
typedef struct {
    const char *b, *j;
    Py_ssize_t n, sb, sj0, sj1;
} Arm;

/* The eq 37 inputs of one instance: s_k = W_k⁻¹ F_o and arm k's internal wrench e_k. */
typedef struct {
    double s[2][6], e[2][6];
    int internal;
} Loads;

/* s_k and e_k from F_o, F_i (or NULL) and the offsets r_k (or NULL), eqs 29 and 31':
 * s_k = [f; n − r_k × f], e_1 = F_i, e_2 = −W_2⁻¹ W_1 F_i = −[f_i; n_i + (r_1 − r_2) × f_i]. */
static inline void fill_loads(const double *f, const double *fi, const double *r1,
                              const double *r2, Loads *out) {
    for (int k = 0; k < 2; k++) {
        const double *r = k == 0 ? r1 : r2;
        for (int i = 0; i < 6; i++) out->s[k][i] = f[i];
        if (r) {
            out->s[k][3] -= r[1] * f[2] - r[2] * f[1];
            out->s[k][4] -= r[2] * f[0] - r[0] * f[2];
            out->s[k][5] -= r[0] * f[1] - r[1] * f[0];
        }
    }
    out->internal = fi != NULL;
    if (fi) {
        for (int i = 0; i < 6; i++) {
            out->e[0][i] = fi[i];
            out->e[1][i] = -fi[i];
        }
        if (r1) {
            double d[3] = {r1[0] - r2[0], r1[1] - r2[1], r1[2] - r2[2]};
            out->e[1][3] -= d[1] * fi[2] - d[2] * fi[1];
            out->e[1][4] -= d[2] * fi[0] - d[0] * fi[2];
            out->e[1][5] -= d[0] * fi[1] - d[1] * fi[0];
        }
    }
}

/* fill_loads, and whether those inputs are finite (0 if one is not). */
static int loads(const double *f, const double *fi, const double *r1, const double *r2,
                 Loads *out) {
    fill_loads(f, fi, r1, r2, out);
    double check = 0.0;
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 6; i++) check += out->s[k][i] * 0.0;
    if (fi)
        for (int i = 0; i < 6; i++) check += (out->e[0][i] + out->e[1][i]) * 0.0;
    return check == 0.0; /* NaN for an inf or NaN */
}

/* a·c, a·a and c·c of one arm, a = Jᵀ s, c = B − Jᵀ e. A NaN or inf of B or J reaches
 * a·a or c·c (it is multiplied by finite numbers), so those tell whether B and J are. */
static void arm_terms(const Arm *arm, const double *s, const double *e, double *ac, double *aa,
                      double *cc) {
    double sa = 0, sq = 0, sc = 0;
    for (Py_ssize_t i = 0; i < arm->n; i++) {
        const char *col = arm->j + i * arm->sj1;
        double a = 0, t = 0;
        for (int r = 0; r < 6; r++) {
            double v = *(const double *)(col + r * arm->sj0);
            a += s[r] * v;
            if (e) t += e[r] * v;
        }
        double c = *(const double *)(arm->b + i * arm->sb) - t;
        sa += a * c;
        sq += a * a;
        sc += c * c;
    }
    *ac = sa;
    *aa = sq;
    *cc = sc;
}

/* The terms of eq 37 (Q = I): num = a1·c1 − a2·c2 + a2·a2, den = a1·a1 + a2·a2,
 * cc = c1·c1 + c2·c2. Returns 1 when den and cc are finite. */
static int theta_instance(const Arm *arm1, const Arm *arm2, const Loads *ld, double *num,
                          double *den, double *cc) {
    double ac1, aa1, cc1, ac2, aa2, cc2;
    arm_terms(arm1, ld->s[0], ld->internal ? ld->e[0] : NULL, &ac1, &aa1, &cc1);
    arm_terms(arm2, ld->s[1], ld->internal ? ld->e[1] : NULL, &ac2, &aa2, &cc2);
    *num = ac1 - ac2 + aa2;
    *den = aa1 + aa2;
    *cc = cc1 + cc2;
    return isfinite(*den) && isfinite(*cc);
}

/* The two items of a list or tuple of length 2 (borrowed), or 0. */
static int pair_items(PyObject *seq, PyObject **first, PyObject **second) {
    if (PyTuple_CheckExact(seq) && PyTuple_GET_SIZE(seq) == 2) {
        *first = PyTuple_GET_ITEM(seq, 0);
        *second = PyTuple_GET_ITEM(seq, 1);
        return 1;
    }
    if (PyList_CheckExact(seq) && PyList_GET_SIZE(seq) == 2) {
        *first = PyList_GET_ITEM(seq, 0);
        *second = PyList_GET_ITEM(seq, 1);
        return 1;
    }
    return 0;
}

/* Acquire B_k and J_k of both arms, each with `batch` leading dimensions of extent m
 * (batch = 0 or 1). Returns the number of views taken (4), or 0 (all released). */
static int take_arms(Py_buffer *views, PyObject *biases, PyObject *jacobians, int batch,
                     Py_ssize_t m, Arm *arms) {
    PyObject *b[2], *j[2];
    if (!pair_items(biases, &b[0], &b[1]) || !pair_items(jacobians, &j[0], &j[1])) return 0;
    int taken = 0;
    for (int k = 0; k < 2; k++) {
        Py_ssize_t bdims[2] = {m, -1};
        if (!get_strided(b[k], &views[taken], batch + 1, batch ? bdims : bdims + 1)) break;
        Py_buffer *vb = &views[taken++];
        Py_ssize_t n = vb->shape[batch];
        Py_ssize_t jdims[3] = {m, 6, n};
        if (!get_strided(j[k], &views[taken], batch + 2, batch ? jdims : jdims + 1)) break;
        Py_buffer *vj = &views[taken++];
        arms[k] = (Arm){vb->buf, vj->buf, n, vb->strides[batch], vj->strides[batch],
                        vj->strides[batch + 1]};
    }
    if (taken == 4) return 4;
    for (int i = 0; i < taken; i++) PyBuffer_Release(&views[i]);
    return 0;
}

/* A (d0,) or (d0, d1) float64 vector/matrix copied out of any layout into out; 0 if unfit. */
static int small_copy(PyObject *obj, int ndim, const Py_ssize_t *dims, double *out) {
    Py_buffer v;
    if (!get_strided(obj, &v, ndim, dims)) return 0;
    Py_ssize_t rows = ndim == 1 ? 1 : v.shape[0], cols = v.shape[ndim - 1];
    for (Py_ssize_t r = 0; r < rows; r++)
        for (Py_ssize_t c = 0; c < cols; c++)
            out[r * cols + c] =
                *(const double *)((const char *)v.buf + (ndim == 1 ? 0 : r * v.strides[0]) +
                                  c * v.strides[ndim - 1]);
    PyBuffer_Release(&v);
    return 1;
}

/* theta_pair(biases, jacobians, wrench, internal, offsets, clamp) -> θ or None
 *   biases (B_1 (n1,), B_2 (n2,)), jacobians (J_1 (6, n1), J_2 (6, n2)) as a list or
 *   tuple; wrench F_o (6,); internal F_i (6,) or None; offsets (2, 3) or None (eq 28);
 *   clamp True or False.
 * Any float64 layout. θ* of eq 37 with Q = I (clamped to [0, 1] with clamp=True), or
 * None when an input does not fit, is not finite, or the load counts as zero
 * (den ≤ ZERO_RATIO · cc): the validating Python path then names the problem or
 * returns 0.5. Called once per control step, hence METH_FASTCALL. */
static PyObject *theta_pair(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "theta_pair takes 6 arguments");
        return NULL;
    }
    PyObject *ointernal = args[3], *ooffsets = args[4], *oclamp = args[5];
    if (oclamp != Py_True && oclamp != Py_False) Py_RETURN_NONE;
    static const Py_ssize_t six[1] = {6}, two_by_three[2] = {2, 3};
    double f[6], fi[6], off[6];
    if (!small_copy(args[2], 1, six, f)) Py_RETURN_NONE;
    int has_internal = ointernal != Py_None, has_offsets = ooffsets != Py_None;
    if (has_internal && !small_copy(ointernal, 1, six, fi)) Py_RETURN_NONE;
    if (has_offsets && !small_copy(ooffsets, 2, two_by_three, off)) Py_RETURN_NONE;
    Loads ld;
    if (!loads(f, has_internal ? fi : NULL, has_offsets ? off : NULL,
               has_offsets ? off + 3 : NULL, &ld))
        Py_RETURN_NONE;
    Py_buffer views[4];
    Arm arms[2];
    if (!take_arms(views, args[0], args[1], 0, -1, arms)) Py_RETURN_NONE;
    double num, den, cc;
    int finite = theta_instance(&arms[0], &arms[1], &ld, &num, &den, &cc);
    for (int i = 0; i < 4; i++) PyBuffer_Release(&views[i]);
    if (!finite || !(den > ZERO_RATIO * cc)) Py_RETURN_NONE;
    double theta = num / den;
    if (!isfinite(theta)) Py_RETURN_NONE;
    if (oclamp == Py_True) theta = theta < 0.0 ? 0.0 : (theta > 1.0 ? 1.0 : theta);
    return PyFloat_FromDouble(theta);
}

/* --- eq 37 over a batch ---------------------------------------------------------------- */

/* An input with `tail` trailing dims of the given extents (-1: any), either shared by the
 * batch (exactly `tail` dims: batch stride 0) or with one leading batch dim whose extent
 * is *m (set by the first batched input when *m < 0). Any float64 strides.
 * Returns 1 on success, 0 when it does not fit (the view released, no exception set). */
static int take_batched(PyObject *obj, Py_buffer *view, int tail, const Py_ssize_t *dims,
                        Py_ssize_t *m, Py_ssize_t *stride) {
    if (PyObject_GetBuffer(obj, view, PyBUF_STRIDES | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        return 0;
    }
    int lead = view->ndim - tail, ok = is_float64(view) && (lead == 0 || lead == 1);
    for (int i = 0; ok && i < tail; i++) ok = dims[i] < 0 || view->shape[lead + i] == dims[i];
    if (ok && lead == 1) {
        if (*m < 0) *m = view->shape[0];
        ok = view->shape[0] == *m;
    }
    if (!ok) {
        PyBuffer_Release(view);
        return 0;
    }
    *stride = lead ? view->strides[0] : 0;
    return 1;
}

/* A 6-vector at p with element stride s. */
static void read6(const char *p, Py_ssize_t s, double *out) {
    for (int i = 0; i < 6; i++) out[i] = *(const double *)(p + i * s);
}

#define CONTIGUOUS_MAX 64 /* joints per arm on the contiguous path */

typedef double pair2 __attribute__((vector_size(16))); /* two doubles (SSE2, NEON) */

static inline pair2 load_pair(const double *p) {
    pair2 v;
    memcpy(&v, p, sizeof v);
    return v;
}

/* arm_terms for a C-contiguous J (6, n) and B (n,) (e NULL for no internal wrench), two
 * joints at a time: a = Jᵀ s and t = Jᵀ e row by row along contiguous memory, then the
 * three sums (pairwise, so rounded differently from arm_terms, by an ulp or so). Inlined
 * with a constant n and e given or not (see arm_terms_row_major), the loops unroll. */
__attribute__((optimize("O3"))) static inline void arm_terms_rows(
    const double *restrict b, const double *restrict j, Py_ssize_t n, const double *s,
    const double *e, double *ac, double *aa, double *cc) {
    pair2 a[CONTIGUOUS_MAX / 2], t[CONTIGUOUS_MAX / 2];
    Py_ssize_t pairs = n / 2, last = n - 1;
    int odd = (int)(n & 1);
    double a_odd = 0.0, t_odd = 0.0;
    for (Py_ssize_t p = 0; p < pairs; p++) a[p] = t[p] = (pair2){0.0, 0.0};
    for (int r = 0; r < 6; r++) {
        const double *row = j + r * n;
        pair2 sr = {s[r], s[r]};
        for (Py_ssize_t p = 0; p < pairs; p++) a[p] += sr * load_pair(row + 2 * p);
        if (odd) a_odd += s[r] * row[last];
        if (e) {
            pair2 er = {e[r], e[r]};
            for (Py_ssize_t p = 0; p < pairs; p++) t[p] += er * load_pair(row + 2 * p);
            if (odd) t_odd += e[r] * row[last];
        }
    }
    pair2 sa = {0.0, 0.0}, sq = sa, sc = sa;
    for (Py_ssize_t p = 0; p < pairs; p++) {
        pair2 c = e ? load_pair(b + 2 * p) - t[p] : load_pair(b + 2 * p);
        sa += a[p] * c;
        sq += a[p] * a[p];
        sc += c * c;
    }
    double sa1 = sa[0] + sa[1], sq1 = sq[0] + sq[1], sc1 = sc[0] + sc[1];
    if (odd) {
        double c = e ? b[last] - t_odd : b[last];
        sa1 += a_odd * c;
        sq1 += a_odd * a_odd;
        sc1 += c * c;
    }
    *ac = sa1;
    *aa = sq1;
    *cc = sc1;
}

/* arm_terms_rows with the common arm sizes (6 and 7 joints) as constants. */
__attribute__((optimize("O3"))) static void arm_terms_row_major(
    const double *b, const double *j, Py_ssize_t n, const double *s, const double *e,
    double *ac, double *aa, double *cc) {
    if (n == 7 && e)
        arm_terms_rows(b, j, 7, s, e, ac, aa, cc);
    else if (n == 7)
        arm_terms_rows(b, j, 7, s, NULL, ac, aa, cc);
    else if (n == 6 && e)
        arm_terms_rows(b, j, 6, s, e, ac, aa, cc);
    else if (n == 6)
        arm_terms_rows(b, j, 6, s, NULL, ac, aa, cc);
    else
        arm_terms_rows(b, j, n, s, e, ac, aa, cc);
}

/* Whether arm's J and B are C-contiguous (then arm_terms_contiguous reads them). */
static int arm_contiguous(const Arm *arm) {
    return arm->n <= CONTIGUOUS_MAX && arm->sb == 8 && arm->sj1 == 8 && arm->sj0 == 8 * arm->n;
}

/* theta_batch(biases, jacobians, wrench, internal, offsets, clamp, out) -> count or None
 *   biases (B_1, B_2) as a list or tuple, each (m, n_k) or (n_k,) (shared by the batch);
 *   jacobians (J_1, J_2), each (m, 6, n_k) or (6, n_k); wrench F_o (m, 6) or (6,);
 *   internal F_i (m, 6), (6,) or None; offsets (2, 3) or None (eq 28); clamp True or
 *   False; out (m,) C-contiguous float64, written. At least one input has the batch dim.
 * Any float64 strides. One pass over the inputs (eq 37 with Q = I, as theta_pair): out[i]
 * is θ* (clamped with clamp=True), or NaN where an input of instance i is not finite or
 * the load counts as zero (den ≤ ZERO_RATIO · cc); the count of those NaNs is returned,
 * and the validating Python path answers when it is not 0. None when a layout does not
 * fit. */
static PyObject *theta_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "theta_batch takes 7 arguments");
        return NULL;
    }
    PyObject *ointernal = args[3], *ooffsets = args[4], *oclamp = args[5];
    if (oclamp != Py_True && oclamp != Py_False) Py_RETURN_NONE;
    PyObject *ob[2], *oj[2];
    if (!pair_items(args[0], &ob[0], &ob[1]) || !pair_items(args[1], &oj[0], &oj[1]))
        Py_RETURN_NONE;
    static const Py_ssize_t two_by_three[2] = {2, 3}, six[1] = {6};
    double off[6];
    int has_internal = ointernal != Py_None, has_offsets = ooffsets != Py_None;
    if (has_offsets && !small_copy(ooffsets, 2, two_by_three, off)) Py_RETURN_NONE;
    for (int i = 0; has_offsets && i < 6; i++)
        if (!isfinite(off[i])) Py_RETURN_NONE;
    Py_buffer views[7];
    int taken = 0;
    Py_ssize_t m = -1, step_b[2], step_j[2], step_f = 0, step_i = 0;
    Arm arms[2];
    int fits = 1;
    for (int k = 0; fits && k < 2; k++) {
        static const Py_ssize_t any[1] = {-1};
        fits = take_batched(ob[k], &views[taken], 1, any, &m, &step_b[k]);
        if (!fits) break;
        Py_buffer *vb = &views[taken++];
        Py_ssize_t n = vb->shape[vb->ndim - 1];
        Py_ssize_t jdims[2] = {6, n};
        fits = take_batched(oj[k], &views[taken], 2, jdims, &m, &step_j[k]);
        if (!fits) break;
        Py_buffer *vj = &views[taken++];
        arms[k] = (Arm){vb->buf, vj->buf, n, vb->strides[vb->ndim - 1],
                        vj->strides[vj->ndim - 2], vj->strides[vj->ndim - 1]};
    }
    Py_buffer *vf = NULL, *vi = NULL, *vo = NULL;
    if (fits && take_batched(args[2], &views[taken], 1, six, &m, &step_f)) vf = &views[taken++];
    if (vf && has_internal && take_batched(ointernal, &views[taken], 1, six, &m, &step_i))
        vi = &views[taken++];
    if (vf && (vi || !has_internal) && m >= 0 &&
        get_buffer(args[6], &views[taken], 1, 1, m, -1))
        vo = &views[taken++];
    if (!vo) {
        for (int i = 0; i < taken; i++) PyBuffer_Release(&views[i]);
        Py_RETURN_NONE;
    }
    const char *f0 = vf->buf, *i0 = vi ? vi->buf : NULL;
    Py_ssize_t sf = vf->strides[vf->ndim - 1], si = vi ? vi->strides[vi->ndim - 1] : 0;
    double *out = (double *)vo->buf;
    int clamp = oclamp == Py_True;
    int fast[2] = {arm_contiguous(&arms[0]), arm_contiguous(&arms[1])};
    Py_ssize_t pending = 0;
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t i = 0; i < m; i++) {
        double f[6], fi[6], num, den, cc;
        read6(f0 + i * step_f, sf, f);
        if (i0) read6(i0 + i * step_i, si, fi);
        Loads ld;
        fill_loads(f, i0 ? fi : NULL, has_offsets ? off : NULL, has_offsets ? off + 3 : NULL,
                   &ld);
        double term[2][3];
        for (int k = 0; k < 2 && i + 8 < m; k++) /* J of the 8th instance ahead */
            for (Py_ssize_t line = 0; line < 6 * arms[k].n * 8; line += 64)
                __builtin_prefetch(arms[k].j + (i + 8) * step_j[k] + line);
        for (int k = 0; k < 2; k++) {
            Arm arm = arms[k];
            arm.b += i * step_b[k];
            arm.j += i * step_j[k];
            const double *e = ld.internal ? ld.e[k] : NULL;
            if (fast[k])
                arm_terms_row_major((const double *)arm.b, (const double *)arm.j, arm.n,
                                    ld.s[k], e, &term[k][0], &term[k][1], &term[k][2]);
            else
                arm_terms(&arm, ld.s[k], e, &term[k][0], &term[k][1], &term[k][2]);
        }
        num = term[0][0] - term[1][0] + term[1][1];
        den = term[0][1] + term[1][1];
        cc = term[0][2] + term[1][2];
        double theta = num / den;
        if (!isfinite(den) || !isfinite(cc) || !(den > ZERO_RATIO * cc) || !isfinite(theta)) {
            out[i] = NAN;
            pending++;
            continue;
        }
        if (clamp) theta = theta < 0.0 ? 0.0 : (theta > 1.0 ? 1.0 : theta);
        out[i] = theta;
    }
    Py_END_ALLOW_THREADS;
    for (int i = 0; i < taken; i++) PyBuffer_Release(&views[i]);
    return PyLong_FromSsize_t(pending);
}

/* --- the two-arm distribution QP (W = [I6 I6]): its own file, in this unit ----------- */

#include "_kernels_distribute.c"
