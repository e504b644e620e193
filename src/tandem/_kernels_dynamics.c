/*
 * tandem._kernels, part: small dense linear algebra, eq 1 and eq 2 (tandem.robots).
 * Not compiled on its own: _kernels.c includes it (one translation unit, so the buffer
 * helpers stay static). See _kernels.c for the conventions.
 */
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
