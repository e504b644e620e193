/* The reference's feed-forward through one arm's task-space model (eq 2), for the fused
 * carry step (_kernels_step.c): a Cholesky factor and solve, and feedforward_core.
 * Included by _kernels.c after _kernels_chain.c (MAX_CHAIN) and before _kernels_step.c. */

/* In-place Cholesky factor (lower, row-major) of an n×n SPD matrix; 0 when not positive. */
static int cholesky_lower(double *a, int n) {
    for (int j = 0; j < n; j++) {
        double d = a[j * n + j];
        for (int k = 0; k < j; k++) d -= a[j * n + k] * a[j * n + k];
        if (!(d > 0.0)) return 0;
        d = sqrt(d);
        a[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double v = a[i * n + j];
            for (int k = 0; k < j; k++) v -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = v / d;
        }
    }
    return 1;
}

/* x = L⁻¹ x for the factor of cholesky_lower. */
static void cholesky_forward(const double *l, int n, double *x) {
    for (int i = 0; i < n; i++) {
        double v = x[i];
        for (int k = 0; k < i; k++) v -= l[i * n + k] * x[k];
        x[i] = v / l[i * n + i];
    }
}

/* x = (L Lᵀ)⁻¹ x for the factor of cholesky_lower. */
static void cholesky_solve(const double *l, int n, double *x) {
    cholesky_forward(l, n, x);
    for (int i = n - 1; i >= 0; i--) {
        double v = x[i];
        for (int k = i + 1; k < n; k++) v -= l[k * n + i] * x[k];
        x[i] = v / l[i * n + i];
    }
}

#define FEEDFORWARD_DAMPING 1e-9

/* The reference's feed-forward through one arm's model (control.carry.feedforward):
 *   τ += Jᵀ Λ (a + J D⁻¹ (d ⊙ q̇)) + (C q̇ + G − G),   Λ = (J D⁻¹ Jᵀ + λ² I)⁻¹,
 *   a (6) = [a; α] less J̇ q̇ (the caller's),
 * λ² = FEEDFORWARD_DAMPING · tr(J D⁻¹ Jᵀ) / 6. Only C q̇ is added when D or Λ⁻¹ is not
 * positive definite (not met on a sane arm). */
static void feedforward_core(const double *mass, const double *jac, const double *bias,
                             const double *grav, const double *qd, const double *damping,
                             Py_ssize_t size, const double *accel, double *tau) {
    int n = (int)size;
    double chol[MAX_CHAIN * MAX_CHAIN], z[6][MAX_CHAIN], w[MAX_CHAIN], lam[36], y[6];
    for (Py_ssize_t i = 0; i < size; i++) tau[i] += bias[i] - grav[i];
    memcpy(chol, mass, (size_t)(n * n) * sizeof(double));
    if (!cholesky_lower(chol, n)) return;
    /* with D = L Lᵀ and Z = L⁻¹ Jᵀ: J D⁻¹ Jᵀ = Zᵀ Z and J D⁻¹ (d ⊙ q̇) = Zᵀ L⁻¹ (d ⊙ q̇) */
    for (int r = 0; r < 6; r++) {
        for (int i = 0; i < n; i++) z[r][i] = jac[r * n + i];
        cholesky_forward(chol, n, z[r]);
    }
    for (int i = 0; i < n; i++) w[i] = damping[i] * qd[i];
    cholesky_forward(chol, n, w);
    double trace = 0.0;
    for (int r = 0; r < 6; r++)
        for (int c = r; c < 6; c++) {
            double v = 0.0;
            for (int i = 0; i < n; i++) v += z[r][i] * z[c][i];
            lam[6 * r + c] = lam[6 * c + r] = v;
        }
    for (int r = 0; r < 6; r++) trace += lam[7 * r];
    for (int r = 0; r < 6; r++) lam[7 * r] += FEEDFORWARD_DAMPING * trace / 6.0;
    if (!cholesky_lower(lam, 6)) return;
    for (int r = 0; r < 6; r++) { /* the joint damping made up for in the task space */
        double v = 0.0;
        for (int i = 0; i < n; i++) v += z[r][i] * w[i];
        y[r] = accel[r] + v;
    }
    cholesky_solve(lam, 6, y);
    for (int r = 0; r < 6; r++)
        for (int i = 0; i < n; i++) tau[i] += jac[r * n + i] * y[r];
}
