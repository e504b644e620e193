/*
 * tandem._kernels: small dense kernels for the hot paths of a 1 kHz control loop.
 *
 * Each function takes NumPy arrays through the buffer protocol (C-contiguous float64,
 * the exact shapes documented below) and writes into output arrays that the caller
 * allocated. A function returns None when an input does not have that layout; the Python
 * caller then takes its pure-NumPy path, which validates the inputs and raises the proper
 * error. So the kernels never decide what is valid: they only make the valid case fast.
 *
 * The Python modules that call them hold the equations and their documentation:
 *   theta_pair       -> tandem.load.theta      (eq 37, one pair)
 *   bias_terms       -> tandem.robots.model    (eq 1)
 *   opspace_core     -> tandem.robots.opspace  (eq 2, dynamically consistent form)
 *   distribute2      -> tandem.load.distribute (the QP of eqs 28, 32, 33)
 *   carry_prepare,
 *   carry_law        -> tandem.control.carry   (eqs 3, 4, 14, 31–33 in 6-D)
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define MAX_TASK 6
#define ZERO_RATIO 0x1p-100 /* tandem.load._zero.ZERO_RATIO: the load counts as zero */
#define TERM_LIMIT 1e150 /* tandem.load.build.TERM_LIMIT: the largest QP term solved */
#define MIN_DAMPING 1e-12 /* the damping's floor at a singularity (a task row J cannot move) */

/* Whether a buffer holds native float64 numbers. */
static int is_float64(const Py_buffer *view) {
    const char *fmt = view->format;
    return fmt != NULL && view->itemsize == 8 &&
           ((fmt[0] == 'd' && fmt[1] == '\0') ||
            ((fmt[0] == '<' || fmt[0] == '=' || fmt[0] == '@') && fmt[1] == 'd' &&
             fmt[2] == '\0'));
}

/* Get a C-contiguous float64 buffer of ndim dims and the given extents (-1: any).
 * Returns 1 on success, 0 when the layout does not fit (no exception left set). */
static int get_buffer(PyObject *obj, Py_buffer *view, int writable, int ndim, Py_ssize_t d0,
                      Py_ssize_t d1) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        PyErr_Clear();
        return 0;
    }
    if (!is_float64(view) || view->ndim != ndim ||
        (d0 >= 0 && view->shape[0] != d0) || (ndim > 1 && d1 >= 0 && view->shape[1] != d1)) {
        PyBuffer_Release(view);
        return 0;
    }
    return 1;
}

#define MAX_BUFFERS 24
typedef struct {
    Py_buffer views[MAX_BUFFERS];
    int count;
} Buffers;

static void release_all(Buffers *b) {
    for (int i = 0; i < b->count; i++) PyBuffer_Release(&b->views[i]);
    b->count = 0;
}

/* Acquire the next buffer; returns its data pointer or NULL (layout mismatch). */
static double *take(Buffers *b, PyObject *obj, int writable, int ndim, Py_ssize_t d0,
                    Py_ssize_t d1) {
    if (b->count >= MAX_BUFFERS) return NULL;
    Py_buffer *v = &b->views[b->count];
    if (!get_buffer(obj, v, writable, ndim, d0, d1)) return NULL;
    b->count++;
    return (double *)v->buf;
}

static Py_ssize_t extent(Buffers *b, int i, int axis) { return b->views[i].shape[axis]; }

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
 * s_k = [f; n − r_k × f], e_1 = F_i, e_2 = −W_2⁻¹ W_1 F_i = −[f_i; n_i + (r_1 − r_2) × f_i].
 * Returns 0 if one of these inputs is not finite. */
static int loads(const double *f, const double *fi, const double *r1, const double *r2,
                 Loads *out) {
    double check = 0.0;
    for (int k = 0; k < 2; k++) {
        const double *r = k == 0 ? r1 : r2;
        for (int i = 0; i < 6; i++) out->s[k][i] = f[i];
        if (r) {
            out->s[k][3] -= r[1] * f[2] - r[2] * f[1];
            out->s[k][4] -= r[2] * f[0] - r[0] * f[2];
            out->s[k][5] -= r[0] * f[1] - r[1] * f[0];
        }
        for (int i = 0; i < 6; i++) check += out->s[k][i] * 0.0;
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
        for (int i = 0; i < 6; i++) check += (out->e[0][i] + out->e[1][i]) * 0.0;
    }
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

/* --- small dense linear algebra ------------------------------------------------------ */

/* The smallest and largest singular values of the m×n matrix x (m ≤ n, row-major), by
 * one-sided Jacobi on its rows (accurate for small singular values). x is overwritten. */
static void singular_value_range(double *x, int m, int n, double *smallest, double *largest) {
    const double eps = 1e-15;
    for (int sweep = 0; sweep < 60; sweep++) {
        int rotated = 0;
        for (int p = 0; p < m - 1; p++) {
            for (int q = p + 1; q < m; q++) {
                double alpha = 0, beta = 0, gamma = 0;
                double *xp = x + (Py_ssize_t)p * n, *xq = x + (Py_ssize_t)q * n;
                for (int k = 0; k < n; k++) {
                    alpha += xp[k] * xp[k];
                    beta += xq[k] * xq[k];
                    gamma += xp[k] * xq[k];
                }
                if (gamma == 0.0 || fabs(gamma) <= eps * sqrt(alpha * beta)) continue;
                rotated = 1;
                double zeta = (beta - alpha) / (2.0 * gamma);
                double t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double c = 1.0 / sqrt(1.0 + t * t), s = c * t;
                for (int k = 0; k < n; k++) {
                    double u = xp[k], v = xq[k];
                    xp[k] = c * u - s * v;
                    xq[k] = s * u + c * v;
                }
            }
        }
        if (!rotated) break;
    }
    double lo = INFINITY, hi = 0.0;
    for (int p = 0; p < m; p++) {
        double norm2 = 0;
        for (int k = 0; k < n; k++) norm2 += x[(Py_ssize_t)p * n + k] * x[(Py_ssize_t)p * n + k];
        if (norm2 < lo) lo = norm2;
        if (norm2 > hi) hi = norm2;
    }
    *smallest = sqrt(lo);
    *largest = sqrt(hi);
}

/* The inverse of the m×m SPD matrix a (row-major) into inv, by Cholesky.
 * Returns 0 when a is not numerically positive definite. */
static int spd_inverse(const double *a, double *inv, int m) {
    double l[MAX_TASK * MAX_TASK] = {0};
    for (int i = 0; i < m; i++) {
        for (int j = 0; j <= i; j++) {
            double s = a[i * m + j];
            for (int k = 0; k < j; k++) s -= l[i * m + k] * l[j * m + k];
            if (i == j) {
                if (!(s > 0.0)) return 0;
                l[i * m + i] = sqrt(s);
            } else {
                l[i * m + j] = s / l[j * m + j];
            }
        }
    }
    /* inv = L⁻ᵀ L⁻¹: first W = L⁻¹ (lower triangular), then inv = Wᵀ W. */
    double w[MAX_TASK * MAX_TASK] = {0};
    for (int col = 0; col < m; col++) {
        for (int i = col; i < m; i++) {
            double s = (i == col) ? 1.0 : 0.0;
            for (int k = col; k < i; k++) s -= l[i * m + k] * w[k * m + col];
            w[i * m + col] = s / l[i * m + i];
        }
    }
    for (int i = 0; i < m; i++) {
        for (int j = i; j < m; j++) {
            double s = 0;
            for (int k = j; k < m; k++) s += w[k * m + i] * w[k * m + j];
            inv[i * m + j] = s;
            inv[j * m + i] = s;
        }
    }
    return 1;
}

/* --- eq 1 ---------------------------------------------------------------------------- */

/* bias_terms(coriolis (n,n), qd (n,), gravity (n,), jdot (6,n), bias (n,), jdot_qd (6,))
 *   -> True, False when a result overflows, or None (layout). bias = C q̇ + G, jdot_qd = J̇ q̇. */
static PyObject *bias_terms(PyObject *self, PyObject *args) {
    PyObject *oc, *oqd, *og, *ojd, *ob, *oout;
    if (!PyArg_UnpackTuple(args, "bias_terms", 6, 6, &oc, &oqd, &og, &ojd, &ob, &oout)) return NULL;
    Buffers bufs = {.count = 0};
    double *qd = take(&bufs, oqd, 0, 1, -1, -1);
    if (!qd) Py_RETURN_NONE;
    Py_ssize_t n = extent(&bufs, 0, 0);
    double *cor = take(&bufs, oc, 0, 2, n, n);
    double *grav = cor ? take(&bufs, og, 0, 1, n, -1) : NULL;
    double *jdot = grav ? take(&bufs, ojd, 0, 2, 6, n) : NULL;
    double *bias = jdot ? take(&bufs, ob, 1, 1, n, -1) : NULL;
    double *out = bias ? take(&bufs, oout, 1, 1, 6, -1) : NULL;
    if (!out) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        double s = grav[i];
        for (Py_ssize_t j = 0; j < n; j++) s += cor[i * n + j] * qd[j];
        bias[i] = s;
    }
    double check = 0;
    for (Py_ssize_t i = 0; i < n; i++) check += bias[i];
    for (int r = 0; r < 6; r++) {
        double s = 0;
        for (Py_ssize_t j = 0; j < n; j++) s += jdot[r * n + j] * qd[j];
        out[r] = s;
        check += s;
    }
    release_all(&bufs);
    if (!isfinite(check)) Py_RETURN_FALSE; /* finite inputs so large the terms overflow */
    Py_RETURN_TRUE;
}

/* --- eq 2 ---------------------------------------------------------------------------- */

/* opspace_core(jac (m,n), minv (n,n), coriolis (n,n), jdot (m,n), qd (n,), gravity (n,),
 *              threshold, max_damping,
 *              lam (m,m), h (m,m), mu (m,), p (m,), jbar (n,m), null (n,n))
 *   -> (sigma_min, damping), or None (layout, or Λ⁻¹ not positive definite).
 * Λ = (J D⁻¹ Jᵀ + λ² I)⁻¹ (λ² > 0 when σ_min/σ_max < threshold), J̄ = D⁻¹ Jᵀ Λ, N = I − J̄ J, K = J̄ᵀ C − Λ J̇,
 * H = K J̄, μ = K q̇, p = J̄ᵀ G. */
static PyObject *opspace_core(PyObject *self, PyObject *args) {
    PyObject *oj, *ominv, *oc, *ojd, *oqd, *og, *olam, *oh, *omu, *op, *ojbar, *onull;
    double threshold, max_damping;
    if (!PyArg_ParseTuple(args, "OOOOOOddOOOOOO", &oj, &ominv, &oc, &ojd, &oqd, &og, &threshold,
                          &max_damping, &olam, &oh, &omu, &op, &ojbar, &onull))
        return NULL;
    Buffers bufs = {.count = 0};
    double *jac = take(&bufs, oj, 0, 2, -1, -1);
    if (!jac) Py_RETURN_NONE;
    int m = (int)extent(&bufs, 0, 0), n = (int)extent(&bufs, 0, 1);
    if (m < 1 || m > MAX_TASK || n < 1) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    double *minv = take(&bufs, ominv, 0, 2, n, n);
    double *cor = minv ? take(&bufs, oc, 0, 2, n, n) : NULL;
    double *jdot = cor ? take(&bufs, ojd, 0, 2, m, n) : NULL;
    double *qd = jdot ? take(&bufs, oqd, 0, 1, n, -1) : NULL;
    double *grav = qd ? take(&bufs, og, 0, 1, n, -1) : NULL;
    double *lam = grav ? take(&bufs, olam, 1, 2, m, m) : NULL;
    double *h = lam ? take(&bufs, oh, 1, 2, m, m) : NULL;
    double *mu = h ? take(&bufs, omu, 1, 1, m, -1) : NULL;
    double *p = mu ? take(&bufs, op, 1, 1, m, -1) : NULL;
    double *jbar = p ? take(&bufs, ojbar, 1, 2, n, m) : NULL;
    double *null = jbar ? take(&bufs, onull, 1, 2, n, n) : NULL;
    if (!null) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    double *work = PyMem_Malloc(sizeof(double) * (size_t)(3 * m * n));
    if (!work) {
        release_all(&bufs);
        return PyErr_NoMemory();
    }
    double *jm = work, *k = work + m * n, *x = work + 2 * m * n;
    double a[MAX_TASK * MAX_TASK];

    /* J D⁻¹ and Λ⁻¹ = J D⁻¹ Jᵀ */
    for (int r = 0; r < m; r++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int i = 0; i < n; i++) s += jac[r * n + i] * minv[i * n + j];
            jm[r * n + j] = s;
        }
    double trace = 0;
    for (int r = 0; r < m; r++) {
        for (int c = r; c < m; c++) {
            double s = 0;
            for (int i = 0; i < n; i++) s += jm[r * n + i] * jac[c * n + i];
            a[r * m + c] = s;
        }
        trace += a[r * m + r];
    }
    for (int r = 0; r < m; r++)
        for (int c = 0; c < r; c++) a[r * m + c] = a[c * m + r];

    /* σ_min(J), and the damping near a singularity */
    double sigma_min = 0.0, sigma_max = 0.0;
    if (m <= n) {
        memcpy(x, jac, sizeof(double) * (size_t)(m * n));
        singular_value_range(x, m, n, &sigma_min, &sigma_max);
    }
    double relative = sigma_max > 0.0 ? sigma_min / sigma_max : 0.0;
    double damping = 0.0;
    if (relative < threshold) {
        double ratio = relative / threshold;
        double scale = max_damping * trace / m;
        if (!(scale > MIN_DAMPING)) scale = MIN_DAMPING;
        damping = scale * (1.0 - ratio * ratio);
        for (int r = 0; r < m; r++) a[r * m + r] += damping;
    }
    if (!spd_inverse(a, lam, m)) {
        PyMem_Free(work);
        release_all(&bufs);
        Py_RETURN_NONE;
    }

    /* J̄ = (J D⁻¹)ᵀ Λ, N = I − J̄ J */
    for (int i = 0; i < n; i++)
        for (int c = 0; c < m; c++) {
            double s = 0;
            for (int r = 0; r < m; r++) s += jm[r * n + i] * lam[r * m + c];
            jbar[i * m + c] = s;
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = (i == j) ? 1.0 : 0.0;
            for (int r = 0; r < m; r++) s -= jbar[i * m + r] * jac[r * n + j];
            null[i * n + j] = s;
        }
    /* K = J̄ᵀ C − Λ J̇, H = K J̄, μ = K q̇, p = J̄ᵀ G */
    for (int r = 0; r < m; r++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int i = 0; i < n; i++) s += jbar[i * m + r] * cor[i * n + j];
            for (int l = 0; l < m; l++) s -= lam[r * m + l] * jdot[l * n + j];
            k[r * n + j] = s;
        }
    for (int r = 0; r < m; r++) {
        for (int c = 0; c < m; c++) {
            double s = 0;
            for (int i = 0; i < n; i++) s += k[r * n + i] * jbar[i * m + c];
            h[r * m + c] = s;
        }
        double s_mu = 0, s_p = 0;
        for (int i = 0; i < n; i++) {
            s_mu += k[r * n + i] * qd[i];
            s_p += jbar[i * m + r] * grav[i];
        }
        mu[r] = s_mu;
        p[r] = s_p;
    }
    double check = 0;
    for (int r = 0; r < m; r++) {
        check += mu[r] + p[r];
        for (int c = 0; c < m; c++) check += h[r * m + c] + lam[r * m + c];
    }
    for (int i = 0; i < n * n; i++) check += null[i];
    PyMem_Free(work);
    release_all(&bufs);
    if (!isfinite(check)) Py_RETURN_NONE; /* overflow: the NumPy path reports it */
    return Py_BuildValue("(dd)", sigma_min, damping);
}

/* --- the two-arm distribution QP (W = [I6 I6]) ----------------------------------------- */

/* distribute2(b1 (n1,), b2 (n2,), j1 (6,n1), j2 (6,n2), wrench (6,), lim1 (n1,), lim2 (n2,),
 *             c (n,), g_rows (n,6), hessian (6,6), gradient (6,), lower (n,), upper (n,))
 *   -> c·c, or None (a layout that does not fit, a limit that is negative or NaN, or a
 *      non-finite result: the caller's NumPy path then names the problem).
 * F_1 = F_o/2 + y, F_2 = F_o/2 − y; τ = c − G y with c_k = B_k − J_kᵀ F_o/2,
 * G = [J_1ᵀ; −J_2ᵀ]; H = GᵀG, g = −Gᵀc; c − τ_max ≤ G y ≤ c + τ_max. */
static PyObject *distribute2(PyObject *self, PyObject *args) {
    PyObject *ob1, *ob2, *oj1, *oj2, *of, *ol1, *ol2, *oc, *og, *oh, *ograd, *olo, *oup;
    if (!PyArg_UnpackTuple(args, "distribute2", 13, 13, &ob1, &ob2, &oj1, &oj2, &of, &ol1, &ol2,
                           &oc, &og, &oh, &ograd, &olo, &oup))
        return NULL;
    Buffers bufs = {.count = 0};
    double *b1 = take(&bufs, ob1, 0, 1, -1, -1);
    double *b2 = b1 ? take(&bufs, ob2, 0, 1, -1, -1) : NULL;
    if (!b2) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    Py_ssize_t n1 = extent(&bufs, 0, 0), n2 = extent(&bufs, 1, 0), n = n1 + n2;
    double *j1 = take(&bufs, oj1, 0, 2, 6, n1);
    double *j2 = j1 ? take(&bufs, oj2, 0, 2, 6, n2) : NULL;
    double *f = j2 ? take(&bufs, of, 0, 1, 6, -1) : NULL;
    double *lim1 = f ? take(&bufs, ol1, 0, 1, n1, -1) : NULL;
    double *lim2 = lim1 ? take(&bufs, ol2, 0, 1, n2, -1) : NULL;
    double *c = lim2 ? take(&bufs, oc, 1, 1, n, -1) : NULL;
    double *g = c ? take(&bufs, og, 1, 2, n, 6) : NULL;
    double *hess = g ? take(&bufs, oh, 1, 2, 6, 6) : NULL;
    double *grad = hess ? take(&bufs, ograd, 1, 1, 6, -1) : NULL;
    double *lo = grad ? take(&bufs, olo, 1, 1, n, -1) : NULL;
    double *up = lo ? take(&bufs, oup, 1, 1, n, -1) : NULL;
    if (!up) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    double half[6];
    for (int r = 0; r < 6; r++) half[r] = 0.5 * f[r];
    double offset = 0, check = 0, hmax = 0;
    int limits_ok = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        int first = i < n1;
        Py_ssize_t col = first ? i : i - n1, cols = first ? n1 : n2;
        const double *jk = first ? j1 : j2;
        double lim = first ? lim1[col] : lim2[col];
        if (!(lim >= 0.0)) limits_ok = 0; /* negative or NaN */
        double s = first ? b1[col] : b2[col];
        for (int r = 0; r < 6; r++) {
            double v = jk[r * cols + col];
            s -= v * half[r];
            g[i * 6 + r] = first ? v : -v;
        }
        c[i] = s;
        lo[i] = s - lim;
        up[i] = s + lim;
        offset += s * s;
    }
    for (int r = 0; r < 6; r++) {
        double s = 0;
        for (Py_ssize_t i = 0; i < n; i++) s -= g[i * 6 + r] * c[i];
        grad[r] = s;
        check += s;
        for (int q = r; q < 6; q++) {
            double t = 0;
            for (Py_ssize_t i = 0; i < n; i++) t += g[i * 6 + r] * g[i * 6 + q];
            hess[r * 6 + q] = t;
            hess[q * 6 + r] = t;
            check += t;
            if (fabs(t) > hmax) hmax = fabs(t);
        }
    }
    release_all(&bufs);
    /* TERM_LIMIT: terms this large overflow inside the solvers; the NumPy path names the
     * input that made them */
    if (!limits_ok || !(offset < TERM_LIMIT) || !(hmax < TERM_LIMIT) || !isfinite(check))
        Py_RETURN_NONE;
    return PyFloat_FromDouble(offset);
}

/* distribute2_finish(c (n,), g_rows (n,6), y (6,), wrench (6,), tau (n,), wrenches (2,6))
 *   -> τᵀτ (NaN or inf when τ or a wrench is not), or None (layout).
 * τ = c − G y, F_1 = F_o/2 + y, F_2 = F_o/2 − y. */
static PyObject *distribute2_finish(PyObject *self, PyObject *args) {
    PyObject *oc, *og, *oy, *of, *otau, *ow;
    if (!PyArg_UnpackTuple(args, "distribute2_finish", 6, 6, &oc, &og, &oy, &of, &otau, &ow))
        return NULL;
    Buffers bufs = {.count = 0};
    double *c = take(&bufs, oc, 0, 1, -1, -1);
    if (!c) Py_RETURN_NONE;
    Py_ssize_t n = extent(&bufs, 0, 0);
    double *g = take(&bufs, og, 0, 2, n, 6);
    double *y = g ? take(&bufs, oy, 0, 1, 6, -1) : NULL;
    double *f = y ? take(&bufs, of, 0, 1, 6, -1) : NULL;
    double *tau = f ? take(&bufs, otau, 1, 1, n, -1) : NULL;
    double *w = tau ? take(&bufs, ow, 1, 2, 2, 6) : NULL;
    if (!w) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    double energy = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double s = c[i];
        for (int r = 0; r < 6; r++) s -= g[i * 6 + r] * y[r];
        tau[i] = s;
        energy += s * s;
    }
    double check = 0.0;
    for (int r = 0; r < 6; r++) {
        w[r] = 0.5 * f[r] + y[r];
        w[6 + r] = 0.5 * f[r] - y[r];
        check += (w[r] + w[6 + r]) * 0.0;
    }
    release_all(&bufs);
    return PyFloat_FromDouble(energy + check); /* NaN when a wrench is not finite */
}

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

static PyMethodDef methods[] = {
    {"bias_terms", bias_terms, METH_VARARGS, "C q̇ + G and J̇ q̇."},
    {"theta_pair", (PyCFunction)(void (*)(void))theta_pair, METH_FASTCALL, "The unclamped θ* of eq 37 for one pair."},
    {"opspace_core", opspace_core, METH_VARARGS, "The dense part of the operational space."},
    {"distribute2", distribute2, METH_VARARGS, "The two-arm distribution QP's matrices."},
    {"distribute2_finish", distribute2_finish, METH_VARARGS, "Torques and wrenches of y."},
    {"carry_prepare", (PyCFunction)(void (*)(void))carry_prepare, METH_FASTCALL, "Wrenches, load and offsets of the carry."},
    {"carry_law", (PyCFunction)(void (*)(void))carry_law, METH_FASTCALL, "The carry's laws, split, energies and V."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "tandem._kernels",
                                    "Small dense kernels for tandem's hot paths.", -1, methods};

PyMODINIT_FUNC PyInit__kernels(void) {
    PyObject *mod = PyModule_Create(&module);
    const char *names[2] = {"ZERO_RATIO", "TERM_LIMIT"};
    const double values[2] = {ZERO_RATIO, TERM_LIMIT};
    for (int i = 0; mod && i < 2; i++) {
        PyObject *value = PyFloat_FromDouble(values[i]);
        if (!value || PyModule_AddObject(mod, names[i], value) != 0) {
            Py_XDECREF(value);
            Py_CLEAR(mod);
        }
    }
    return mod;
}
