/*
 * tandem._kernels, part: one whole control step of a team in one call
 * (tandem.control.carry_step): the carry (carry_step) and the positioning before it
 * (position_step).
 * Not compiled on its own: _kernels.c includes it after the chain, load and carry parts,
 * whose functions it chains: chain_compute (eq 1's terms), prepare_core (the sensors),
 * theta_instance (eq 37) or terms_core and the simplex (the N-arm shares), the path, and
 * law_core (eqs 3, 4, 31–33 and V of eq 14). Each of those is the kernel of a Python
 * path that documents it; the tests hold this call to those paths.
 *
 * params (float64), laid out by tandem.control.carry_step.CarryStep:
 *   [0] N, [1] K (path segments), [2:24] law (22): kp (6), kv (6), ks_inv (6), kf, 1/k_s,
 *   1/k_r, m̂; [24:27] ĉ in the leader's grasp frame; [27:33] F_i; [33:36] the leader's
 *   grasp offset (world); [36:45] its grasp rotation (world, row-major);
 *   [45 : 45 + 8K] segments: start [s], duration [s], start point (3), displacement (3);
 *   the last waypoint (3), where the path holds; per arm, two positioning targets of 18
 *   (the approach and the hold): R_start (9), p_start (3), displacement (3) and the
 *   rotation vector log(R_end R_startᵀ) (3); the tracking block (18 + 6N): [feed-forward
 *   on (0/1), blend on (0/1), the blend's start t0 [s], its duration T [s], the leader's
 *   pose blend duration T_p [s], 0], the pose offset δ (6) [m, rad], the followers'
 *   damping k_d (6) [N s/m, N m s/rad], then the wrench blend's offset Δ_k (N × 6)
 *   [N, N m], then the plan's grasp wrenches F_p,k (N × 6) [N, N m] and whether they are
 *   set (1) (CarryStep.plan_wrenches; carry_core writes each step's held wrenches
 *   there); then each arm's chain (tandem.robots.chain);
 *   then each arm's joint damping d_k (n_k) [N m s/rad] (for the feed-forward).
 * carry_step's out (float64): torques (Σ n_k), wrenches (N,6), desired (N,6), load (6),
 *   offsets (N,3), shares (N), scalars (5): E(θ), E(1/N), V, |e1 position|, the worst
 *   force error; then held (N,6), the wrenches the arms hold (desired plus the blend).
 */

#define STEP_FIXED 45

/* (s, ds/dτ, d²s/dτ²) of the minimum-jerk profile at τ (clamped), as control.path.min_jerk. */
static void min_jerk3(double tau, double *out) {
    if (tau <= 0.0) {
        out[0] = out[1] = out[2] = 0.0;
        return;
    }
    if (tau >= 1.0) {
        out[0] = 1.0, out[1] = out[2] = 0.0;
        return;
    }
    double t2 = tau * tau, t3 = t2 * tau;
    out[0] = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    out[1] = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
    out[2] = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
}

/* The path's position, velocity and acceleration at t, as control.path.MinJerkPath.at. */
static void path_at(const double *seg, int segments, double t, double *p, double *v,
                    double *a) {
    for (int i = 0; i < segments; i++) {
        const double *sg = seg + 8 * i;
        double local = t - sg[0], duration = sg[1];
        if (local < duration) {
            double tau = local / duration, s = 0.0, ds = 0.0, dds = 0.0;
            if (tau >= 1.0) {
                s = 1.0;
            } else if (tau > 0.0) {
                double t2 = tau * tau, t3 = t2 * tau;
                s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
                ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
                dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
            }
            for (int k = 0; k < 3; k++) {
                p[k] = sg[2 + k] + s * sg[5 + k];
                v[k] = (ds / duration) * sg[5 + k];
                a[k] = (dds / (duration * duration)) * sg[5 + k];
            }
            return;
        }
    }
    const double *last = seg + 8 * segments; /* the last waypoint */
    for (int k = 0; k < 3; k++) p[k] = last[k], v[k] = 0.0, a[k] = 0.0;
}

/* The exact minimiser of Σ_k (α_k θ_k² − 2 β_k θ_k) on the simplex, as
 * load.shares._simplex_small (the same steps in the same order). */
static void simplex_core(Py_ssize_t count, const double *alpha, const double *beta,
                         double *theta) {
    int pos[MAX_ARMS], npos = 0, nfree = 0;
    for (Py_ssize_t k = 0; k < count; k++) {
        theta[k] = 0.0;
        if (alpha[k] > 0.0) pos[npos++] = (int)k;
        else nfree++;
    }
    if (nfree) {
        double total = 0.0;
        for (int i = 0; i < npos; i++) total += (beta[pos[i]] > 0.0 ? beta[pos[i]] : 0.0) / alpha[pos[i]];
        if (total <= 1.0) {
            double used = 0.0;
            for (int i = 0; i < npos; i++) {
                int k = pos[i];
                theta[k] = (beta[k] > 0.0 ? beta[k] : 0.0) / alpha[k];
                used += theta[k];
            }
            double rest = (1.0 - used) / (double)nfree;
            for (Py_ssize_t k = 0; k < count; k++)
                if (!(alpha[k] > 0.0)) theta[k] = rest;
            return;
        }
    }
    int order[MAX_ARMS];
    for (int i = 0; i < npos; i++) { /* stable sort by −β (insertion) */
        int k = pos[i], j = i;
        while (j > 0 && -beta[order[j - 1]] > -beta[k]) order[j] = order[j - 1], j--;
        order[j] = k;
    }
    double cum_inv = 0.0, cum_t = 0.0, nu = 0.0;
    int chosen = 0;
    for (int m = 0; m < npos; m++) {
        int k = order[m];
        double inv = 1.0 / alpha[k];
        cum_inv += inv;
        cum_t += beta[k] * inv;
        if (cum_t - beta[k] * cum_inv <= 1.0) chosen = m + 1, nu = (cum_t - 1.0) / cum_inv;
    }
    int stiff = -1;
    for (int m = 0; m < chosen; m++) {
        int k = order[m];
        double value = (beta[k] - nu) / alpha[k];
        theta[k] = value > 0.0 ? value : 0.0;
        if (stiff < 0 || alpha[k] < alpha[stiff]) stiff = k;
    }
    if (stiff < 0) return; /* not reached: the first branch takes a team with no costed arm */
    theta[stiff] = 0.0;
    double sum = 0.0;
    for (Py_ssize_t k = 0; k < count; k++) sum += theta[k];
    theta[stiff] = 1.0 - sum > 0.0 ? 1.0 - sum : 0.0;
}

/* One team's inputs and eq 1's terms at the step's state. */
typedef struct {
    Py_ssize_t count, n[MAX_ARMS], total, size;
    int segments;
    const double *prm, *targets, *tracking, *damping, *chain[MAX_ARMS];
    double *q[MAX_ARMS], *qd[MAX_ARMS], *reading[MAX_ARMS];
    double *mass[MAX_ARMS], *bias[MAX_ARMS], *grav[MAX_ARMS], *jac[MAX_ARMS], *pose[MAX_ARMS];
    double jdot_qd[MAX_ARMS][6]; /* J̇ q̇ of each end-effector (the feed-forward's) */
} Team;

/* Work arrays for the terms: D, C q̇ + G, G, J, pose of each arm (the GIL serialises calls). */
static double team_work[MAX_ARMS][MAX_CHAIN * MAX_CHAIN + 8 * MAX_CHAIN + 16];

/* Read the params' layout (size numbers at prm) into team: 1, or 0 when it does not fit. */
static int team_layout(const double *prm, Py_ssize_t size, Team *team) {
    if (size <= STEP_FIXED) return 0;
    Py_ssize_t count = (Py_ssize_t)prm[0];
    int segments = (int)prm[1];
    Py_ssize_t at = STEP_FIXED + 8 * (Py_ssize_t)segments + 3;
    if (count < 2 || count > MAX_ARMS || segments < 1 || at + 48 * count + 19 > size) return 0;
    team->count = count, team->segments = segments, team->prm = prm, team->size = size;
    team->targets = prm + at, team->total = 0;
    at += 36 * count;
    team->tracking = prm + at;
    at += 19 + 12 * count;
    for (Py_ssize_t k = 0; k < count; k++) {
        team->chain[k] = prm + at;
        Py_ssize_t n = chain_length(team->chain[k], size - at);
        if (!n) return 0;
        team->n[k] = n;
        at += CHAIN_HEADER + CHAIN_JOINT * n;
        team->total += n;
    }
    team->damping = prm + at; /* each arm's joint damping d (n_k), after the chains */
    at += team->total;
    for (Py_ssize_t k = 0; k < count; k++) {
        Py_ssize_t m = team->n[k];
        team->mass[k] = team_work[k], team->bias[k] = team->mass[k] + m * m;
        team->grav[k] = team->bias[k] + m, team->jac[k] = team->grav[k] + m;
        team->pose[k] = team->jac[k] + 6 * m;
    }
    return at == size;
}

/* Each arm's terms of eq 1 at the state team->q, team->qd. */
static void team_terms(Team *team) {
    for (Py_ssize_t k = 0; k < team->count; k++)
        chain_compute(team->chain[k], (int)team->n[k], team->q[k], team->qd[k], team->mass[k],
                      team->bias[k], team->grav[k], team->jac[k], team->pose[k], NULL,
                      team->jdot_qd[k], NULL);
}

/* Read the params' layout, take the state's buffers (args: qs, qds, readings) and compute
 * each arm's terms. Returns 1, or 0 when a layout does not fit (buffers taken are in b). */
static int team_take(Buffers *b, PyObject *params, PyObject *const *state, Team *team) {
    double *prm = take(b, params, 0, 1, -1, -1);
    if (!prm || !team_layout(prm, extent(b, 0, 0), team)) return 0;
    Py_ssize_t count = team->count;
    if (!take_each(b, state[0], count, 0, 1, -1, team->n, team->q) ||
        !take_each(b, state[1], count, 0, 1, -1, team->n, team->qd) ||
        !take_each(b, state[2], count, 0, 1, 6, NULL, team->reading))
        return 0;
    team_terms(team);
    return 1;
}

/* The sizes of carry_step's and position_step's outputs. */
static Py_ssize_t carry_out_size(const Team *tm) { return tm->total + 22 * tm->count + 11; }
static Py_ssize_t position_out_size(const Team *tm) { return tm->total + 22 * tm->count + 8; }

/* Whether every entry of out is finite (else the caller takes the NumPy path). */
static int all_finite(const double *out, Py_ssize_t size) {
    for (Py_ssize_t i = 0; i < size; i++)
        if (!isfinite(out[i])) return 0;
    return 1;
}

/* The plan's grasp points from the last held wrenches F_p,k, not the readings
 * (HeldPlan._plan_grasps): each gripper at R_ee exp(k_r⁻¹ R_eeᵀ M_p,k), p_ee + k_s⁻¹ f_p,k,
 * and r_k from the estimated COM as prepare_core; prm: 1/k_s [21], 1/k_r [22], ĉ [24:27]. */
static void plan_offsets(Py_ssize_t count, double *const *pose, const double *planned,
                         const double *prm, double *offsets) {
    double grip_p[MAX_ARMS][3], rvec[3], rdef[9], first_r[9];
    const double *t0 = pose[0], *com = prm + 24;
    for (Py_ssize_t k = 0; k < count; k++)
        for (int i = 0; i < 3; i++) grip_p[k][i] = pose[k][4 * i + 3] + planned[6 * k + i] * prm[21];
    for (int i = 0; i < 3; i++)
        rvec[i] = (t0[i] * planned[3] + t0[4 + i] * planned[4] + t0[8 + i] * planned[5]) * prm[22];
    rotation_exp3(rvec, rdef);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            first_r[3 * i + j] =
                t0[4 * i] * rdef[j] + t0[4 * i + 1] * rdef[3 + j] + t0[4 * i + 2] * rdef[6 + j];
    for (int i = 0; i < 3; i++) {
        double c = first_r[3 * i] * com[0] + first_r[3 * i + 1] * com[1] +
                   first_r[3 * i + 2] * com[2] + grip_p[0][i];
        for (Py_ssize_t k = 0; k < count; k++) offsets[3 * k + i] = grip_p[k][i] - c;
    }
}

/* The carry step at t of a team whose terms are in (team_terms): writes out (the layout
 * of carry_step's); 1, or 0 for a case the Python path decides. */
static int carry_core(Team *tm, double t, double *out) {
    Py_ssize_t count = tm->count;
    const double *prm = tm->prm;
    double *tau[MAX_ARMS], *wrenches = out + tm->total, *desired = wrenches + 6 * count,
                           *load = desired + 6 * count, *offsets = load + 6,
                           *shares = offsets + 3 * count, *scalars = shares + count,
                           *held = scalars + 5;
    for (Py_ssize_t k = 0, offset = 0; k < count; offset += tm->n[k], k++) tau[k] = out + offset;
    /* the sensors, the load at the path's acceleration, the grasp points */
    double position[3], velocity[3], accel[3], prep[6], ref[18];
    path_at(prm + STEP_FIXED, tm->segments, t, position, velocity, accel);
    prep[0] = prm[23], prep[1] = accel[0], prep[2] = accel[1], prep[3] = accel[2];
    prep[4] = prm[21], prep[5] = prm[22];
    prepare_core(count, tm->pose, tm->reading, prm + 24, prep, wrenches, load, offsets, NULL);
    /* the plan's grasp points from the last held wrenches (not with a split given) */
    double *planned = (double *)tm->tracking + 18 + 6 * count; /* the params' own memory */
    int plan = tm->tracking[5] == 0.0 && planned[6 * count] != 0.0;
    if (plan) plan_offsets(count, tm->pose, planned, prm, offsets);
    /* the shares: θ* of eq 37 for two arms, the simplex optimum for N */
    const double *internal = prm + 27;
    static const double zero6[6] = {0, 0, 0, 0, 0, 0};
    int shares_ok = 1;
    if (count == 2) {
        Loads ld;
        Arm arms[2];
        for (int k = 0; k < 2; k++)
            arms[k] = (Arm){(const char *)tm->bias[k], (const char *)tm->jac[k], tm->n[k],
                            sizeof(double), tm->n[k] * (Py_ssize_t)sizeof(double), sizeof(double)};
        double num, den, cc;
        if (tm->tracking[5] != 0.0) { /* a split given for this step (CarryStep.set_split):
                                       * eq 31 at θ = ½ with the parameters' F_i */
            shares[0] = shares[1] = 0.5;
        } else {
            shares_ok = loads(load, internal, offsets, offsets + 3, &ld) &&
                        theta_instance(&arms[0], &arms[1], &ld, &num, &den, &cc) &&
                        den > ZERO_RATIO * cc && isfinite(num / den);
            if (shares_ok) {
                double theta = num / den;
                theta = theta < 0.0 ? 0.0 : (theta > 1.0 ? 1.0 : theta);
                shares[0] = theta, shares[1] = 1.0 - theta;
            }
        }
    } else {
        double moved[MAX_ARMS * 6], alpha[MAX_ARMS], beta[MAX_ARMS];
        terms_core(count, tm->jac, tm->bias, tm->n, load, offsets, moved, alpha, beta);
        for (Py_ssize_t k = 0; k < count; k++)
            if (!isfinite(alpha[k]) || !isfinite(beta[k])) shares_ok = 0;
        if (shares_ok) simplex_core(count, alpha, beta, shares);
        internal = zero6;
    }
    if (!shares_ok) return 0;
    /* the blends of the phase switch (CarryController._blend_offset, _pose_offset):
     * F_d,k += (1 − s) Δ_k, and the leader's target moves by (1 − s_p) δ, s and s_p the
     * min-jerk phases of (t − t0)/T and (t − t0)/T_p */
    const double *track = tm->tracking;
    double extra[MAX_ARMS * 6], offset[6] = {0, 0, 0, 0, 0, 0}, rate[6] = {0, 0, 0, 0, 0, 0};
    double deflection[MAX_ARMS * 6] = {0}; /* −[ḟ/k_s; ṅ/k_r] of the blend of each F_d,k */
    double pose_accel[6] = {0, 0, 0, 0, 0, 0};
    int blend = track[1] != 0.0;
    if (blend) {
        double mj[3];
        min_jerk3(track[3] > 0.0 ? (t - track[2]) / track[3] : 1.0, mj);
        for (Py_ssize_t i = 0; i < 6 * count; i++) extra[i] = (1.0 - mj[0]) * track[18 + i];
        if (track[3] > 0.0)
            for (Py_ssize_t i = 0; i < 6 * count; i++)
                deflection[i] = (mj[1] / track[3]) * track[18 + i] * (i % 6 < 3 ? prm[21] : prm[22]);
        if (track[4] > 0.0) {
            double T = track[4];
            min_jerk3((t - track[2]) / T, mj);
            for (int i = 0; i < 6; i++) {
                offset[i] = (1.0 - mj[0]) * track[6 + i];
                rate[i] = -(mj[1] / T) * track[6 + i];
            }
            for (int i = 0; i < 6; i++) pose_accel[i] = -(mj[2] / (T * T)) * track[6 + i];
        }
    }
    for (int i = 0; i < 3; i++) {
        ref[i] = position[i] + prm[33 + i] + offset[i];
        ref[3 + i] = velocity[i] + rate[i] + deflection[i];
        ref[15 + i] = rate[3 + i] + deflection[3 + i];
    }
    if (blend && track[4] > 0.0) { /* exp((1 − s_p) δ_r) R_grasp */
        double rot[9];
        rotation_exp3(offset + 3, rot);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                ref[6 + 3 * i + j] = rot[3 * i] * prm[36 + j] + rot[3 * i + 1] * prm[39 + j] +
                                     rot[3 * i + 2] * prm[42 + j];
    } else {
        memcpy(ref + 6, prm + 36, 9 * sizeof(double));
    }
    law_core(count, shares, tm->jac, tm->bias, tm->grav, tm->mass, tm->qd, tm->n, tm->pose[0], wrenches,
             load, offsets, internal, prm + 2, ref, blend ? extra : NULL, tau, desired, held,
             scalars);
    const double *damping[MAX_ARMS];
    for (Py_ssize_t k = 0, at = 0; k < count; at += tm->n[k], k++) damping[k] = tm->damping + at;
    if (track[0] != 0.0) /* each follower's damping on its twist less the reference's */
        for (Py_ssize_t k = 1; k < count; k++) {
            double r[3], w[3], u[6];
            for (int i = 0; i < 3; i++) r[i] = offsets[3 * k + i] - offsets[i];
            cross3c(rate + 3, r, w);
            for (int i = 0; i < 6; i++) {
                double v = 0.0, ref_v = (i < 3 ? velocity[i] + rate[i] + w[i] : rate[i]) +
                                        deflection[6 * k + i];
                for (Py_ssize_t j = 0; j < tm->n[k]; j++) v += tm->jac[k][i * tm->n[k] + j] * tm->qd[k][j];
                u[i] = -track[12 + i] * (v - ref_v);
            }
            double add[MAX_CHAIN];
            jt_times(tm->jac[k], (int)tm->n[k], u, add);
            for (Py_ssize_t j = 0; j < tm->n[k]; j++) tau[k][j] += add[j];
        }
    if (track[0] != 0.0) /* the reference's acceleration through each arm's model */
        for (Py_ssize_t k = 0; k < count; k++) {
            /* [a + α_p + α × r_k; α] at grasp k (r_k from the leader's grasp), less J̇ q̇ */
            double r[3], w[3], ref_a[6];
            for (int i = 0; i < 3; i++) r[i] = offsets[3 * k + i] - offsets[i];
            cross3c(pose_accel + 3, r, w);
            for (int i = 0; i < 3; i++)
                ref_a[i] = accel[i] + pose_accel[i] + w[i], ref_a[3 + i] = pose_accel[3 + i];
            for (int i = 0; i < 6; i++) ref_a[i] -= tm->jdot_qd[k][i];
            feedforward_core(tm->mass[k], tm->jac[k], tm->bias[k], tm->grav[k], tm->qd[k], damping[k],
                             tm->n[k], ref_a, tau[k]);
        }
    int done = all_finite(out, carry_out_size(tm));
    if (plan && done) memcpy(planned, held, 6 * (size_t)count * sizeof(double));
    return done;
}

/* carry_step(params, t, qs (N-tuple), qds (N-tuple), readings (N-tuple), out) -> True or
 * None. None: an input without the layout above, a non-finite term, or a case the Python
 * path decides (a two-arm load that counts as zero): the caller then takes
 * CarryController's own path. */
static PyObject *carry_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "carry_step takes 6 arguments");
        return NULL;
    }
    double t = PyFloat_AsDouble(args[1]);
    if (t == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    Buffers b = {.count = 0};
    Team tm;
    int ok = team_take(&b, args[0], args + 2, &tm);
    double *out = ok ? take(&b, args[5], 1, 1, carry_out_size(&tm), -1) : NULL;
    ok = out != NULL && carry_core(&tm, t, out);
    release_all(&b);
    if (!ok) Py_RETURN_NONE;
    Py_RETURN_TRUE;
}

/* The positioning step of a team whose terms are in (team_terms): writes out (the
 * layout of position_step's); 1, or 0 for a non-finite output. */
static int position_core(Team *tm, long which, double s, double rate, double *out) {
    Py_ssize_t count = tm->count;
    const double *prm = tm->prm;
    double *wrenches = out + tm->total, *grasps = wrenches + 6 * count;
    double *total = grasps + 16 * count, *scalars = total + 6;
    double prep[6] = {0.0, 0.0, 0.0, 0.0, prm[21], prm[22]}, load[6], offsets[3 * MAX_ARMS];
    static const double zero3[3] = {0, 0, 0};
    prepare_core(count, tm->pose, tm->reading, zero3, prep, wrenches, load, offsets, grasps);
    double energy = 0.0, position_error = 0.0;
    for (Py_ssize_t k = 0, offset = 0; k < count; offset += tm->n[k], k++) {
        const double *tg = tm->targets + 36 * k + 18 * which;
        double target[16], twist[6], vec[3], rot[9], err[6];
        for (int i = 0; i < 3; i++) vec[i] = s * tg[15 + i];
        rotation_exp3(vec, rot);
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++)
                target[4 * i + j] =
                    rot[3 * i] * tg[j] + rot[3 * i + 1] * tg[3 + j] + rot[3 * i + 2] * tg[6 + j];
            target[4 * i + 3] = tg[9 + i] + s * tg[12 + i];
            twist[i] = rate * tg[12 + i], twist[3 + i] = rate * tg[15 + i];
        }
        target[12] = target[13] = target[14] = 0.0, target[15] = 1.0;
        pose_pd_core(tm->jac[k], tm->grav[k], tm->pose[k], tm->qd[k], target, twist, prm + 2, tm->n[k],
                     out + offset, err);
        if (k == 0) position_error = sqrt(err[0] * err[0] + err[1] * err[1] + err[2] * err[2]);
        for (Py_ssize_t i = 0; i < tm->n[k]; i++) energy += tm->bias[k][i] * tm->bias[k][i];
    }
    /* the readings summed at the leader's grasp (control.wrist.shift_wrench) */
    for (int i = 0; i < 6; i++) total[i] = wrenches[i];
    for (Py_ssize_t k = 1; k < count; k++) {
        double d[3], m[3];
        for (int i = 0; i < 3; i++) d[i] = grasps[16 * k + 4 * i + 3] - grasps[4 * i + 3];
        cross3c(d, wrenches + 6 * k, m);
        for (int i = 0; i < 3; i++)
            total[i] += wrenches[6 * k + i], total[3 + i] += wrenches[6 * k + 3 + i] + m[i];
    }
    scalars[0] = energy, scalars[1] = position_error;
    return all_finite(out, position_out_size(tm));
}

/* position_step(params, which (0: approach, 1: hold), s, rate, qs, qds, readings, out)
 * -> True or None. Before the carry every arm runs the positioning PD (pose_pd_core) to
 * its target at phase s ∈ [0, 1] with rate ṡ [1/s] (control.path.interpolate_pose):
 *   pose = [exp(s ρ) R_start, p_start + s δ], twist = ṡ [δ; ρ].
 * out: torques (Σ n_k), wrenches (N,6) and the grippers' poses (N,4,4) as the sensors
 * read them (prepare_core), the wrenches summed at the leader's grasp (6), and (2):
 * [Σ_k |B_k|², |e_1 position|]. */
static PyObject *position_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "position_step takes 8 arguments");
        return NULL;
    }
    long which = PyLong_AsLong(args[1]);
    double s = PyFloat_AsDouble(args[2]), rate = PyFloat_AsDouble(args[3]);
    if (PyErr_Occurred()) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    Buffers b = {.count = 0};
    Team tm;
    int ok = (which == 0 || which == 1) && team_take(&b, args[0], args + 4, &tm);
    double *out = ok ? take(&b, args[7], 1, 1, position_out_size(&tm), -1) : NULL;
    ok = out != NULL && position_core(&tm, which, s, rate, out);
    release_all(&b);
    if (!ok) Py_RETURN_NONE;
    Py_RETURN_TRUE;
}
