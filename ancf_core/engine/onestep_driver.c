/* One-step implicit integrators (Bathe's scheme as TR-BDF2, first-order generalized-alpha) on a
   compiled model: the C half of ancf_core/engine/onestep_compiled.py, the same algorithm as
   ancf_core/engine/onestep.py's PythonOneStep (whose docstring derives every formula) step for
   step and operation for operation, so the two agree to round-off.

   Appended after ida_driver.c to the C that CasADi generates for the engine's RESIDUAL and
   NEWTON (ancf_core/engine/stepper.py): it uses that file's SUNDIALS declarations, the
   generated functions' prototypes, its pattern check (pattern_problem), buffers (Work,
   work_alloc), LU set-up (lu_alloc), scatter and create-failure macros. The Newton matrix
   is factored by SUNDIALS' band (or dense) LU, in the index-1 form with the positions
   eliminated (R of onestep_reduced.py: red_alloc, os_setup, os_solve); a step is residuals,
   back-substitutions and, when Newton slows or cj moves, one factorisation (after an input
   change from the saved parts of the last evaluated matrix, os_reform). With Kelvin-Voigt
   damping adaptive Bathe weighs its error estimate (os_damped, onestep_damping.py).
   ancf_onestep_create returns NULL and says why; the other functions return 0 or a
   SUNDIALS-like flag (< 0, IDA's meanings). */

int SUNLinSolInitialize(SUNLinearSolver S);
int SUNLinSolSetup(SUNLinearSolver S, SUNMatrix A);
int SUNLinSolSolve(SUNLinearSolver S, SUNMatrix A, N_Vector x, N_Vector b, sunrealtype tol);
int SUNMatZero(SUNMatrix A);
sunrealtype **SUNBandMatrix_Cols(SUNMatrix A);
sunindextype SUNBandMatrix_StoredUpperBandwidth(SUNMatrix A);
sunindextype SUNDlsMat_bandGBTRF(sunrealtype **a, sunindextype n, sunindextype mu,
                                 sunindextype ml, sunindextype smu, sunindextype *p);

/* the constants of ancf_core/engine/onestep.py, with their reasons there */
#define OS_NEWTON_TOL 0.33
#define OS_NEWTON_TOL_ALPHA 0.033
#define OS_MAX_ITERS 4
#define OS_RATE_MAX 0.9
#define OS_RATE_REFACTOR 0.05
#define OS_RATE_REFACTOR_JUMP 0.3
#define OS_REFORM_CALLS 1
#define OS_DAMPED_SHAPE 4.0 /* onestep_damping.SHAPE */
#define OS_DENSE_SHARE 0.3 /* backends.DENSE_SHARE: R's band wider than this is dense */
#define OS_CJ_REUSE 0.25
#define OS_SS_FRESH 20.0
#define OS_REMEASURE_STEPS 20
#define OS_MAX_FAILS 10
#define OS_GROW 2.0
#define OS_SHRINK 0.2
#define OS_SAFETY 0.9
#define OS_HOLD 1.5
#define OS_H_FIRST 1e-5
#define OS_LANDING_SLACK 1e-6
enum { OS_TOO_MUCH_WORK = -1, OS_ERR_FAIL = -3, OS_CONV_FAIL = -4, OS_LSETUP_FAIL = -6,
       OS_ILL_INPUT = -22 };
enum { OS_BATHE = 0, OS_ALPHA = 1 };

void ancf_onestep_free(void *h);

typedef struct {
  SUNContext ctx;
  N_Vector x, b;
  SUNMatrix A, Az; /* the Newton matrix; the consistency matrix (ancf_onestep_consistent) */
  SUNLinearSolver LS, LSz;
  int n, np, banded, method, nalg, npos, refactor, rate_known, z_ready, split, jump;
  long calls, jcall, taken; /* taken: steps since the (re)start (OS_REMEASURE_STEPS) */
  int after; /* an input change's first step not taken yet (os_one_step) */
  int z_exact; /* the consistency matrix is constant: one Newton step is exact (os_z_newton) */
  double hchange; /* the step the previous change's first step proposed, 0: none yet */
  double c[3], rtol, step, h, cj_f, rate_j, h_prev, t, targ, cjarg, tj;
  long maxsteps;
  /* nsteps, nfevals, nlinsetups, netfails, nncfails, nniters, ncsetups, njevals */
  long counts[8];
  int *alg, *pos, *vel, *isalg;
  double *atol, *p, *J, *J0, *yn, *ypn, *y, *yp, *yg, *ypg, *w, *a, *bb, *y0, *ev, *evp, *F;
  double *yg_prev;
  /* the last accepted step's start: its t, y, y', and the predictor's h_prev, yg_prev then
     (ancf_onestep_rewind); a non-landing solve interpolates inside that step (os_dense) */
  double ts, hps, *ys, *yps, *ygs;
  /* the last evaluated Newton matrix: values at cj_f, its state (tj, yj, ypj), its parts
     dF/dy, dF/dy' once split (os_reform); jump: 1 after an input change until the solve
     call ends; calls: solve calls ended, jcall: their count when the matrix was evaluated */
  double *Jv, *Jy, *Jyp, *yj, *ypj;
  /* adaptive Bathe's weights of the damped modes (onestep_damping.py): the velocity block's
     nd nonzeros (dk among J's, at di, dj), M and D there, W's matrix and LU on xf, bf;
     dslot the damping time's entry of p, mknown: M taken, dfact: factored for eta_f */
  int damped, dslot, nd, mknown, dfact, *di, *dj;
  long *dk;
  double horizon, eta_f, *Md, *Dd;
  N_Vector xf, bf;
  SUNMatrix Af;
  SUNLinearSolver LSf;
  /* the Newton solve on R, J with the positions eliminated (onestep_reduced.py; red = 0: on
     J): the nr unknowns keep (U) and their index redof, vel's index in U (velr); J's
     nonzeros ka, kb at (pos_i, pos_i), (pos_i, vel_i) and their values av, bv; J's nrd
     nonzeros rdk in U's rows and columns, at R's (rdi, rdj); the nre nonzeros rek at
     (U row rer, pos_i rei, at y's epos), folded into R's (rer, velr[rei]) with coef = J / av,
     sorted by row (row r's from rptr[r] to rptr[r + 1]) */
  int red, rbanded, nr, rml, rmu, rsmu, *rpiv, *keep, *redof, *velr, *rdi, *rdj, *rer, *rei, *epos;
  long nrd, nre, *ka, *kb, *rdk, *rek, *rptr;
  double *av, *bv, *coef, *rinv, **rcols; /* banded R: its LU's columns, 1 / its pivots */
  N_Vector xr, br;
  SUNMatrix Ar;
  SUNLinearSolver LSr;
  Work g; /* the generated functions' buffers (ida_driver.c) */
  const casadi_int *colind, *row;
} OneStep;

/* sqrt(mean((x w)^2)) over the entries idx[0 ... m-1] (all m when idx is NULL) */
static double wrms(const double *x, const double *w, const int *idx, int m) {
  double sum = 0.0;
  int i;
  for (i = 0; i < m; ++i) {
    int j = idx ? idx[i] : i;
    double z = x[j] * w[j];
    sum += z * z;
  }
  return sqrt(sum / m);
}

/* F at (t, y, yp) into d->F; nonzero when the generated code fails or F is not finite */
static int os_residual(OneStep *d, double t, const double *y, const double *yp) {
  int i;
  d->targ = t;
  d->g.arg[0] = &d->targ;
  d->g.arg[1] = y;
  d->g.arg[2] = yp;
  d->g.arg[3] = d->p;
  d->g.res[0] = d->F;
  d->counts[1]++;
  if (ancf_implicit_residual(d->g.arg, d->g.res, d->g.iw, d->g.work, 0)) return 1;
  for (i = 0; i < d->n; ++i)
    if (!isfinite(d->F[i])) return 1;
  return 0;
}

/* J(cj) at (t, y, yp) into out; 0 or OS_LSETUP_FAIL */
static int os_jacobian(OneStep *d, double t, const double *y, const double *yp, double cj,
                       double *out) {
  d->targ = t;
  d->cjarg = cj;
  d->g.arg[0] = &d->targ;
  d->g.arg[1] = y;
  d->g.arg[2] = yp;
  d->g.arg[3] = d->p;
  d->g.arg[4] = &d->cjarg;
  d->g.res[0] = out;
  d->counts[7]++;
  return ancf_implicit_newton(d->g.arg, d->g.res, d->g.iw, d->g.work, 0) ? OS_LSETUP_FAIL : 0;
}

/* R's entry (r, c) in its band or dense storage */
static double *r_entry(OneStep *d, int r, int c) {
  return d->rbanded ? SUNBandMatrix_Column(d->Ar, c) + (r - c)
                    : SUNDenseMatrix_Column(d->Ar, c) + r;
}

/* the nonzeros J in the Newton matrix, factored for cj; 0 or OS_LSETUP_FAIL */
static int os_setup(OneStep *d, const double *J, double cj) {
  long k, nnz = d->colind[d->n];
  d->counts[2]++;
  for (k = 0; k < nnz; ++k)
    if (!isfinite(J[k])) return OS_LSETUP_FAIL;
  if (d->red) { /* R = J[U, U] with the positions' columns folded into their velocities' */
    long e;
    for (k = 0; k < d->npos; ++k) {
      d->av[k] = J[d->ka[k]];
      d->bv[k] = J[d->kb[k]];
    }
    SUNMatZero(d->Ar);
    for (k = 0; k < d->nrd; ++k) *r_entry(d, d->rdi[k], d->rdj[k]) = J[d->rdk[k]];
    for (e = 0; e < d->nre; ++e) {
      int i = d->rei[e];
      d->coef[e] = J[d->rek[e]] / d->av[i];
      *r_entry(d, d->rer[e], d->velr[i]) += -d->coef[e] * d->bv[i];
      if (!isfinite(d->coef[e])) return OS_LSETUP_FAIL;
    }
    if (d->rbanded) { /* SUNDIALS' band LU, its solve here (band_solve) */
      int j;
      if (SUNDlsMat_bandGBTRF(d->rcols, d->nr, d->rmu, d->rml, d->rsmu, d->rpiv) != 0)
        return OS_LSETUP_FAIL;
      for (j = 0; j < d->nr; ++j) d->rinv[j] = 1.0 / d->rcols[j][d->rsmu];
    } else if (SUNLinSolSetup(d->LSr, d->Ar) != 0) {
      return OS_LSETUP_FAIL;
    }
    d->cj_f = cj;
    return 0;
  }
  SUNMatZero(d->A); /* the LU overwrote it */
  scatter(d->A, d->n, d->banded, d->colind, d->row, J);
  if (SUNLinSolSetup(d->LS, d->A) != 0) return OS_LSETUP_FAIL; /* > 0: a zero pivot */
  d->cj_f = cj;
  return 0;
}

/* b = A^-1 b (in place) for the band LU of SUNDlsMat_bandGBTRF in cols (smu stored upper,
   ml lower diagonals, pivots p), as SUNDlsMat_bandGBTRS computes it but multiplying by the
   pivots' reciprocals rinv: the back-substitution's division is on its critical path (perf:
   SUNDIALS' solve of R was a quarter of a 96-element run, most of it there) */
static void band_solve(double **cols, int n, int smu, int ml, const int *p, const double *rinv,
                       double *b) {
  int k, i;
  for (k = 0; k < n - 1; ++k) { /* L y = P b */
    int l = p[k], last = k + ml < n - 1 ? k + ml : n - 1;
    const double *col = cols[k] + smu;
    double mult = b[l];
    if (l != k) {
      b[l] = b[k];
      b[k] = mult;
    }
    for (i = k + 1; i <= last; ++i) b[i] += mult * col[i - k];
  }
  for (k = n - 1; k >= 0; --k) { /* U x = y */
    const double *col = cols[k] + smu;
    int first = k - smu > 0 ? k - smu : 0;
    double mult = -(b[k] *= rinv[k]);
    for (i = first; i < k; ++i) b[i] += mult * col[i - k];
  }
}

/* d->x = J^-1 d->b with the factored matrix: on R when red (the positions from their
   kinematic rows after it, ReducedLu.solve); 0 or 1 */
static int os_solve(OneStep *d) {
  double *b = N_VGetArrayPointer(d->b), *x = N_VGetArrayPointer(d->x), *br, *xr;
  long e;
  int j, i;
  if (!d->red) return SUNLinSolSolve(d->LS, d->A, d->x, d->b, 0.0) != 0;
  br = N_VGetArrayPointer(d->br);
  {
    const double *coef = d->coef;
    const int *epos = d->epos, *keep = d->keep;
    const long *rptr = d->rptr;
    for (j = 0, e = 0; j < d->nr; ++j) { /* r_U - J[U, e] (r_e / a), row by row */
      double t = b[keep[j]];
      for (; e < rptr[j + 1]; ++e) t -= coef[e] * b[epos[e]];
      br[j] = t;
    }
  }
  if (d->rbanded) {
    band_solve(d->rcols, d->nr, d->rsmu, d->rml, d->rpiv, d->rinv, br);
    xr = br;
  } else {
    if (SUNLinSolSolve(d->LSr, d->Ar, d->xr, d->br, 0.0) != 0) return 1;
    xr = N_VGetArrayPointer(d->xr);
  }
  for (i = 0; i < d->npos; ++i)
    x[d->pos[i]] = (b[d->pos[i]] - d->bv[i] * xr[d->velr[i]]) / d->av[i];
  for (j = 0; j < d->nr; ++j) x[d->keep[j]] = xr[j];
  return 0;
}

/* J(cj) evaluated at (t, y, yp) and factored; 0 or OS_LSETUP_FAIL (PythonOneStep._factor) */
static int os_factor(OneStep *d, double t, const double *y, const double *yp, double cj) {
  if (os_jacobian(d, t, y, yp, cj, d->Jv)) return OS_LSETUP_FAIL;
  d->tj = t;
  memcpy(d->yj, y, d->n * sizeof(double));
  memcpy(d->ypj, yp, d->n * sizeof(double));
  d->split = 0;
  d->refactor = 0;
  d->rate_known = 0;
  d->jcall = d->calls;
  if (d->damped) {
    long k, nnz = d->colind[d->n];
    if (!d->mknown) { /* M once (constant), from J(0) at the same point: the parts too */
      if (os_jacobian(d, t, y, yp, 0.0, d->Jy)) return OS_LSETUP_FAIL;
      for (k = 0; k < nnz; ++k) d->Jyp[k] = (d->Jv[k] - d->Jy[k]) / cj;
      d->split = 1;
      for (k = 0; k < d->nd; ++k) d->Md[k] = d->Jyp[d->dk[k]];
      d->mknown = 1;
    }
    for (k = 0; k < d->nd; ++k) d->Dd[k] = d->Jv[d->dk[k]] - cj * d->Md[k];
    d->dfact = 0;
  }
  return os_setup(d, d->Jv, cj);
}

/* J(cj) of the last evaluated state factored without evaluating it again: its parts split
   once (an evaluation at cj = 0), kept until the next evaluation; the Newton rate measured
   without the stale cj's share still holds (PythonOneStep._reform) */
static int os_reform(OneStep *d, double cj) {
  long k, nnz = d->colind[d->n];
  if (!d->split) {
    if (os_jacobian(d, d->tj, d->yj, d->ypj, 0.0, d->Jy)) return OS_LSETUP_FAIL;
    for (k = 0; k < nnz; ++k) d->Jyp[k] = (d->Jv[k] - d->Jy[k]) / d->cj_f;
    d->split = 1;
  }
  for (k = 0; k < nnz; ++k) d->J[k] = d->Jy[k] + cj * d->Jyp[k];
  return os_setup(d, d->J, cj);
}

/* est (n entries, the positions' estimate at pos) weighted by W of onestep_damping.py for
   eta = p[dslot]: est_pos = (4 M + eta D)^-1 (4 M + (eta^2 / T) D) est_pos; 0, 1 if the LU
   failed (DampedModes.weigh) */
static int os_damped(OneStep *d, double *est) {
  double eta = d->p[d->dslot], c2, *b = N_VGetArrayPointer(d->bf), *x;
  int i, k;
  if (!(eta > 0)) return 0;
  if (!d->dfact || eta != d->eta_f) {
    SUNMatZero(d->Af);
    for (k = 0; k < d->nd; ++k)
      SUNBandMatrix_Column(d->Af, d->dj[k])[d->di[k] - d->dj[k]] =
          OS_DAMPED_SHAPE * d->Md[k] + eta * d->Dd[k];
    if (SUNLinSolSetup(d->LSf, d->Af) != 0) return 1;
    d->dfact = 1;
    d->eta_f = eta;
  }
  c2 = eta * eta / d->horizon;
  memset(b, 0, d->npos * sizeof(double));
  for (k = 0; k < d->nd; ++k)
    b[d->di[k]] += (OS_DAMPED_SHAPE * d->Md[k] + c2 * d->Dd[k]) * est[d->pos[d->dj[k]]];
  if (SUNLinSolSolve(d->LSf, d->Af, d->xf, d->bf, 0.0) != 0) return 1;
  x = N_VGetArrayPointer(d->xf);
  for (i = 0; i < d->npos; ++i) est[d->pos[i]] = x[i];
  return 0;
}

/* x = LU^-1 rhs (rhs may be d->F) */
static int os_backsolve(OneStep *d, const double *rhs, double *x) {
  memcpy(N_VGetArrayPointer(d->b), rhs, d->n * sizeof(double));
  if (os_solve(d)) return 1;
  memcpy(x, N_VGetArrayPointer(d->x), d->n * sizeof(double));
  return 0;
}

/* Modified Newton on F(t, a + s y, b + s cj y) = 0 from y (in place): 0 converged, 1 not.
   Before a second iteration measures it, the rate is the matrix's own (rate_j) plus
   |r - 1| / (r + 1), r = cj / cj_f, what the stale cj adds (PythonOneStep._newton) */
static int os_newton(OneStep *d, double t, const double *a, double s, double cj, double *y) {
  double ratio = cj / d->cj_f, scale = 2.0 / (1.0 + ratio), q = fabs(ratio - 1.0) / (ratio + 1.0);
  double old = 0.0, rate = 0.0, sc = s * cj, norm, ss;
  double tol = d->method == OS_ALPHA ? OS_NEWTON_TOL_ALPHA : OS_NEWTON_TOL;
  double *delta = N_VGetArrayPointer(d->x);
  int i, k;
  for (k = 0; k < OS_MAX_ITERS; ++k) {
    for (i = 0; i < d->n; ++i) {
      d->ev[i] = (a ? a[i] : 0.0) + s * y[i];
      d->evp[i] = d->bb[i] + sc * y[i];
    }
    d->counts[5]++;
    if (os_residual(d, t, d->ev, d->evp)) return 1;
    memcpy(N_VGetArrayPointer(d->b), d->F, d->n * sizeof(double));
    if (os_solve(d)) return 1;
    for (i = 0; i < d->n; ++i) {
      delta[i] = delta[i] * (-scale / s);
      y[i] = y[i] + delta[i];
    }
    norm = wrms(delta, d->w, NULL, d->n);
    if (k == 0) {
      old = norm;
      if (norm <= 1e-4 * tol) return 0;
      if (!d->rate_known) {
        ss = OS_SS_FRESH;
      } else {
        rate = d->rate_j + q < OS_RATE_MAX ? d->rate_j + q : OS_RATE_MAX;
        ss = rate / (1.0 - rate);
      }
    } else {
      rate = pow(norm / old, 1.0 / k);
      if (rate > OS_RATE_MAX) return 1;
      ss = rate / (1.0 - rate);
      d->rate_j = rate - q > 0.0 ? rate - q : 0.0;
      d->rate_known = 1;
    }
    if (ss * norm <= tol) {
      if (rate > (d->jump ? OS_RATE_REFACTOR_JUMP : OS_RATE_REFACTOR)) d->refactor = 1;
      return 0;
    }
  }
  return 1;
}

/* One stage: y solves F(t, a + s y, b + s cj y) = 0 (b in d->bb), from the predictor y0
   (d->y0); 0, 1 (not converged on a fresh matrix) or a flag < 0. A cj moved beyond
   OS_CJ_REUSE re-forms the Jacobian after an input change, while the solve call lasts (the
   change's transient shrinks and regrows the steps), if it was evaluated in this call or the
   OS_REFORM_CALLS before; elsewhere it evaluates a new one: the error estimate is filtered
   through this matrix, and a stale one lets the stiff modes' error through
   (PythonOneStep._stage) */
static int os_stage(OneStep *d, double t, const double *a, double s, double cj, double *y) {
  int attempt, i, flag;
  for (attempt = 0; attempt < 2; ++attempt) {
    int moved = !d->refactor && fabs(cj / d->cj_f - 1.0) > OS_CJ_REUSE;
    int fresh = d->refactor || (moved && !(d->jump && d->calls - d->jcall <= OS_REFORM_CALLS));
    flag = 0;
    if (fresh) {
      for (i = 0; i < d->n; ++i) {
        d->ev[i] = (a ? a[i] : 0.0) + s * d->y0[i];
        d->evp[i] = d->bb[i] + s * cj * d->y0[i];
      }
      flag = os_factor(d, t, d->ev, d->evp, cj);
    } else if (moved) {
      flag = os_reform(d, cj);
    }
    if (flag) return flag;
    memcpy(y, d->y0, d->n * sizeof(double));
    if (!os_newton(d, t, a, s, cj, y)) return 0;
    if (fresh) return 1;
    d->refactor = 1;
  }
  return 1;
}

/* One attempt of size h from (t, yn, ypn) into d->y, d->yp; err: WRMS error estimate of the
   positions (Bathe only). 0, 1 (Newton failed: retry smaller) or a flag < 0. */
static int os_attempt(OneStep *d, double h, double *err) {
  int i, flag, n = d->n;
  double *yn = d->yn, *ypn = d->ypn, *y = d->y, *yp = d->yp;
  *err = 0.0;
  for (i = 0; i < n; ++i) d->w[i] = 1.0 / (d->rtol * fabs(yn[i]) + d->atol[i]);
  if (d->method == OS_ALPHA) {
    double am = d->c[0], af = d->c[1], gm = d->c[2], cj = am / (af * gm * h);
    for (i = 0; i < n; ++i) {
      d->a[i] = (1.0 - af) * yn[i];
      d->bb[i] = ypn[i] - am * (yn[i] + h * ypn[i]) / (gm * h);
      d->y0[i] = yn[i] + h * ypn[i];
    }
    flag = os_stage(d, d->t + af * h, d->a, af, cj, y);
    if (flag) return flag;
    for (i = 0; i < n; ++i) yp[i] = ypn[i] + (y[i] - yn[i] - h * ypn[i]) / (gm * h);
    for (i = 0; i < d->nalg; ++i) yp[d->alg[i]] = 0.0;
    return 0;
  } else {
    double g = d->c[0], cj = (2.0 + sqrt(2.0)) / h, C;
    double *yg = d->yg, *ypg = d->ypg, *r = d->ev, *est = d->evp;
    double tau = g * h, dp = (1.0 - g) * d->h_prev, f = tau / dp;
    for (i = 0; i < n; ++i) {
      d->bb[i] = -cj * yn[i] - ypn[i];
      d->y0[i] = yn[i] + tau * ypn[i];
      if (d->h_prev > 0.0) d->y0[i] = d->y0[i] + (d->yg_prev[i] - yn[i] + dp * ypn[i]) * (f * f);
    }
    if (d->h_prev > 0.0)
      for (i = 0; i < d->nalg; ++i) {
        int j = d->alg[i];
        d->y0[j] = yn[j] + (yn[j] - d->yg_prev[j]) * f;
      }
    flag = os_stage(d, d->t + g * h, NULL, 1.0, cj, yg);
    if (flag) return flag;
    for (i = 0; i < n; ++i) ypg[i] = d->bb[i] + cj * yg[i];
    for (i = 0; i < d->nalg; ++i) ypg[d->alg[i]] = 0.0;
    for (i = 0; i < n; ++i) {
      d->bb[i] = ((1.0 - g) / g * yn[i] - yg[i] / (g * (1.0 - g))) / h;
      d->y0[i] = yn[i] + h * ypn[i] + (yg[i] - yn[i] - g * h * ypn[i]) / (g * g);
    }
    for (i = 0; i < d->nalg; ++i) {
      int j = d->alg[i];
      d->y0[j] = yn[j] + (yg[j] - yn[j]) / g;
    }
    flag = os_stage(d, d->t + h, NULL, 1.0, cj, y);
    if (flag) return flag;
    for (i = 0; i < n; ++i) yp[i] = d->bb[i] + cj * y[i];
    for (i = 0; i < d->nalg; ++i) yp[d->alg[i]] = 0.0;
    /* the position error, filtered through J(cj)^-1 cj (Hosea & Shampine) */
    C = (-3.0 * g * g + 4.0 * g - 2.0) / (12.0 * (2.0 - g));
    memset(r, 0, n * sizeof(double));
    for (i = 0; i < d->npos; ++i) {
      int v = d->vel[i];
      r[d->pos[i]] = 2.0 * C * h * d->cj_f * ((y[v] - yg[v]) / (1.0 - g) - (yg[v] - yn[v]) / g);
    }
    if (os_backsolve(d, r, est)) return OS_LSETUP_FAIL;
    if (d->damped && os_damped(d, est)) return OS_LSETUP_FAIL;
    *err = wrms(est, d->w, d->pos, d->npos);
    return 0;
  }
}

/* One accepted step towards tout, retried smaller on failure; 0 or a flag */
static int os_one_step(OneStep *d, double tout) {
  double planned, h, err = 0.0;
  int fails = 0, landing, flag;
  /* the first step after an input change: at most what the last change's first proposed */
  if (d->after && d->hchange > 0.0 && d->hchange < d->h) d->h = d->hchange;
  planned = d->step > 0 ? d->step : d->h;
  h = planned;
  if (d->step <= 0 && isfinite(tout)) { /* equal steps to tout */
    double m = ceil((tout - d->t) / planned - OS_LANDING_SLACK);
    h = (tout - d->t) / (m > 1.0 ? m : 1.0);
  }
  for (;;) {
    landing = tout - d->t <= h * (1.0 + OS_LANDING_SLACK);
    if (landing) h = tout - d->t;
    flag = os_attempt(d, h, &err);
    if (flag < 0) return flag;
    if (flag == 0 && !(d->step <= 0 && err > 1.0)) break;
    fails++;
    if (flag > 0) {
      d->counts[4]++;
      h *= 0.25;
      d->refactor = 1;
    } else { /* the Jacobian at t_n still holds; the new cj re-forms the matrix */
      double f = OS_SAFETY * pow(err, -1.0 / 3.0);
      d->counts[3]++;
      h *= f > OS_SHRINK ? f : OS_SHRINK;
    }
    if (fails == OS_MAX_FAILS || h < 1e-12 * (fabs(d->t) > 1.0 ? fabs(d->t) : 1.0))
      return flag > 0 ? OS_CONV_FAIL : OS_ERR_FAIL;
  }
  d->ts = d->t;
  d->hps = d->h_prev;
  memcpy(d->ys, d->yn, d->n * sizeof(double));
  memcpy(d->yps, d->ypn, d->n * sizeof(double));
  if (d->method == OS_BATHE) memcpy(d->ygs, d->yg_prev, d->n * sizeof(double));
  d->t = landing ? tout : d->t + h;
  memcpy(d->yn, d->y, d->n * sizeof(double));
  memcpy(d->ypn, d->yp, d->n * sizeof(double));
  d->h_prev = h;
  if (d->method == OS_BATHE) memcpy(d->yg_prev, d->yg, d->n * sizeof(double));
  d->counts[0]++;
  if (++d->taken % OS_REMEASURE_STEPS == 0) d->rate_known = 0; /* since the (re)start */
  if (d->step <= 0) {
    double f = OS_SAFETY * pow(err > 1e-12 ? err : 1e-12, -1.0 / 3.0), grown;
    if (f >= 1.0 && f < OS_HOLD) f = 1.0;
    f = f > OS_SHRINK ? f : OS_SHRINK;
    grown = h * (f < OS_GROW ? f : OS_GROW);
    d->h = landing && fails == 0 && planned > grown ? planned : grown;
  }
  if (d->after) {
    d->after = 0;
    d->hchange = d->h;
  }
  return 0;
}

/* The velocity block of the Newton matrix's pattern and W's matrix (os_damped); NULL or the
   call that failed */
static const char *damped_alloc(OneStep *d, int dslot, double horizon) {
  int *where, i, c, lb = 0, ub = 0;
  long k, m = 0;
  if (!(where = (int *)malloc(d->n * sizeof(int)))) return "malloc (the velocity map)";
  for (i = 0; i < d->n; ++i) where[i] = -1;
  for (i = 0; i < d->npos; ++i) where[d->vel[i]] = i;
  for (c = 0; c < 2; ++c) { /* count, then fill */
    long nd = 0;
    int j;
    for (j = 0; j < d->n; ++j) {
      if (where[j] < 0) continue;
      for (k = d->colind[j]; k < d->colind[j + 1]; ++k) {
        int r = where[d->row[k]];
        if (r < 0) continue;
        if (c == 1) {
          d->dk[nd] = k, d->di[nd] = r, d->dj[nd] = where[j];
          if (r - where[j] > lb) lb = r - where[j];
          if (where[j] - r > ub) ub = where[j] - r;
        }
        nd++;
      }
    }
    if (c == 0) {
      m = nd;
      d->dk = (long *)calloc(m + 1, sizeof(long));
      d->di = (int *)calloc(m + 1, sizeof(int));
      d->dj = (int *)calloc(m + 1, sizeof(int));
      d->Md = (double *)calloc(m + 1, sizeof(double));
      d->Dd = (double *)calloc(m + 1, sizeof(double));
      if (!d->dk || !d->di || !d->dj || !d->Md || !d->Dd) {
        free(where);
        return "calloc (the velocity block)";
      }
    }
  }
  free(where);
  d->nd = (int)m;
  if (!(d->xf = N_VNew_Serial(d->npos, d->ctx))) return "N_VNew_Serial (W's solution)";
  if (!(d->bf = N_VNew_Serial(d->npos, d->ctx))) return "N_VNew_Serial (W's right side)";
  {
    const char *failed = lu_alloc(d->ctx, d->xf, d->npos, 1, lb, ub, &d->Af, &d->LSf);
    if (failed) return failed;
  }
  d->damped = 1;
  d->dslot = dslot;
  d->horizon = horizon > 1.0 ? horizon : 1.0;
  return NULL;
}

/* R's maps and LU (os_setup, os_solve; band, or dense when its band is wider than
   OS_DENSE_SHARE of it) when every position's row of the Newton matrix's pattern holds that
   position and its velocity only (reducible in onestep_reduced.py); d->red stays 0 otherwise.
   NULL or the call that failed */
static const char *red_alloc(OneStep *d) {
  int *slot, i, j, n = d->n, lb = 0, ub = 0, ok = 1;
  long k, nkin = 0, nrd = 0, nre = 0;
  if (d->npos == 0) return NULL;
  if (!(slot = (int *)malloc(n * sizeof(int)))) return "malloc (the positions' map)";
  for (j = 0; j < n; ++j) slot[j] = -1;
  for (i = 0; i < d->npos; ++i) {
    if (slot[d->pos[i]] >= 0 || d->pos[i] == d->vel[i]) ok = 0;
    slot[d->pos[i]] = i;
  }
  for (j = 0; j < n && ok; ++j)
    for (k = d->colind[j]; k < d->colind[j + 1]; ++k) {
      int r = (int)d->row[k];
      if (slot[r] >= 0) {
        nkin++;
        if (j != d->pos[slot[r]] && j != d->vel[slot[r]]) ok = 0;
      } else if (slot[j] >= 0) {
        nre++;
      } else {
        nrd++;
      }
    }
  if (!ok || nkin != 2L * d->npos) {
    free(slot);
    return NULL;
  }
  d->nr = n - d->npos;
  d->nrd = nrd;
  d->nre = nre;
  d->keep = (int *)calloc(d->nr + 1, sizeof(int));
  d->redof = (int *)calloc(n, sizeof(int));
  d->velr = (int *)calloc(d->npos, sizeof(int));
  d->ka = (long *)calloc(d->npos, sizeof(long));
  d->kb = (long *)calloc(d->npos, sizeof(long));
  d->av = (double *)calloc(d->npos, sizeof(double));
  d->bv = (double *)calloc(d->npos, sizeof(double));
  d->rdk = (long *)calloc(nrd + 1, sizeof(long));
  d->rdi = (int *)calloc(nrd + 1, sizeof(int));
  d->rdj = (int *)calloc(nrd + 1, sizeof(int));
  d->rek = (long *)calloc(nre + 1, sizeof(long));
  d->rer = (int *)calloc(nre + 1, sizeof(int));
  d->rei = (int *)calloc(nre + 1, sizeof(int));
  d->coef = (double *)calloc(nre + 1, sizeof(double));
  d->epos = (int *)calloc(nre + 1, sizeof(int));
  d->rptr = (long *)calloc(d->nr + 1, sizeof(long));
  if (!d->keep || !d->redof || !d->velr || !d->ka || !d->kb || !d->av || !d->bv || !d->rdk ||
      !d->rdi || !d->rdj || !d->rek || !d->rer || !d->rei || !d->coef || !d->epos || !d->rptr) {
    free(slot);
    return "calloc (the reduced matrix's maps)";
  }
  for (j = 0, i = 0; j < n; ++j) {
    d->redof[j] = slot[j] >= 0 ? -1 : i;
    if (slot[j] < 0) d->keep[i++] = j;
  }
  for (i = 0; i < d->npos; ++i) d->velr[i] = d->redof[d->vel[i]];
  nrd = 0;
  for (j = 0; j < n; ++j)
    for (k = d->colind[j]; k < d->colind[j + 1]; ++k) {
      int r = (int)d->row[k], ri, ci;
      if (slot[r] >= 0) {
        if (j == r) d->ka[slot[r]] = k; else d->kb[slot[r]] = k;
        continue;
      }
      ri = d->redof[r];
      if (slot[j] >= 0) {
        d->rptr[ri + 1]++;
        ci = d->velr[slot[j]];
      } else {
        d->rdk[nrd] = k, d->rdi[nrd] = ri, d->rdj[nrd] = ci = d->redof[j];
        nrd++;
      }
      if (ri - ci > lb) lb = ri - ci;
      if (ci - ri > ub) ub = ci - ri;
    }
  for (i = 0; i < d->nr; ++i) d->rptr[i + 1] += d->rptr[i];
  { /* the folded nonzeros by row, each row's in column order */
    long *next = (long *)malloc((d->nr + 1) * sizeof(long));
    if (!next) {
      free(slot);
      return "malloc (the rows' fill counters)";
    }
    memcpy(next, d->rptr, (d->nr + 1) * sizeof(long));
    for (j = 0; j < n; ++j)
      for (k = d->colind[j]; k < d->colind[j + 1]; ++k) {
        int r = (int)d->row[k];
        long e;
        if (slot[r] >= 0 || slot[j] < 0) continue;
        e = next[d->redof[r]]++;
        d->rek[e] = k, d->rer[e] = d->redof[r], d->rei[e] = slot[j], d->epos[e] = j;
      }
    free(next);
  }
  free(slot);
  if (!(d->xr = N_VNew_Serial(d->nr, d->ctx))) return "N_VNew_Serial (R's solution)";
  if (!(d->br = N_VNew_Serial(d->nr, d->ctx))) return "N_VNew_Serial (R's right side)";
  {
    const char *failed;
    d->rbanded = lb + ub + 1 <= OS_DENSE_SHARE * d->nr;
    failed = lu_alloc(d->ctx, d->xr, d->nr, d->rbanded, lb, ub, &d->Ar, &d->LSr);
    if (failed) return failed;
  }
  if (d->rbanded) {
    d->rml = lb, d->rmu = ub;
    d->rsmu = (int)SUNBandMatrix_StoredUpperBandwidth(d->Ar);
    if (!(d->rcols = SUNBandMatrix_Cols(d->Ar))) return "SUNBandMatrix_Cols (R's columns)";
    if (d->rsmu < lb + ub && d->rsmu < d->nr - 1) return "SUNBandMatrix (R's fill-in band)";
    if (!(d->rpiv = (int *)calloc(d->nr, sizeof(int)))) return "calloc (R's pivots)";
    if (!(d->rinv = (double *)calloc(d->nr, sizeof(double)))) return "calloc (R's 1 / pivots)";
  }
  d->red = 1;
  return NULL;
}

#define DRIVER_FREE ancf_onestep_free /* for ida_driver.c's NEED, MADE, CALL, HELPED */

/* A one-step integrator for n unknowns. lband < 0: dense LU; method 0 Bathe (coef: gamma),
   1 generalized-alpha (coef: alpha_m, alpha_f, gamma); step > 0 fixed step (s), else adaptive;
   alg: the nalg algebraic unknowns; pos, vel: the npos positions and their velocities in y;
   np: entries of the parameter vector; dslot: the damping time's entry of it (adaptive
   Bathe weighs the error of the damped modes, os_damped; -1: none) and horizon the run's
   duration (s) it assumes. NULL on failure, the reason in why (len bytes). */
void *ancf_onestep_create(int n, int lband, int uband, double rtol, const double *atol,
                          const int *alg, int nalg, const int *pos, const int *vel, int npos,
                          int method, const double *coef, double step, long maxsteps, int np,
                          int dslot, double horizon, char *why, int len) {
  const casadi_int *sp = ancf_implicit_newton_sparsity_out(0);
  long np_model = nnz_of(ancf_implicit_residual_sparsity_in(3));
  OneStep *d = NULL;
  int i;
  if (!why || len < 0) len = 0;
  if (len > 0) why[0] = 0;
  NEED(n > 0 && atol && coef && (alg || nalg == 0) && ((pos && vel) || npos == 0),
       "n = %d unknowns, atol %s, coef %s, alg %s, pos/vel %s: expected n > 0 and the arrays",
       n, atol ? "given" : "NULL", coef ? "given" : "NULL", alg ? "given" : "NULL",
       pos && vel ? "given" : "NULL");
  NEED(method == OS_BATHE || method == OS_ALPHA, "method %d: expected 0 (Bathe) or 1 "
       "(generalized-alpha)", method);
  NEED(method == OS_ALPHA || npos > 0 || step > 0, "an adaptive step needs the positions "
       "(npos = %d)", npos);
  NEED(np == np_model, "the library's model has %ld parameters, the driver was given %d",
       np_model, np);
  NEED(dslot >= -1 && dslot < np, "damping slot %d outside -1 ... %d", dslot, np - 1);
  NEED(horizon > 0 && isfinite(horizon), "horizon %g s: expected a positive duration", horizon);
  for (i = 0; i < nalg; ++i)
    NEED(alg[i] >= 0 && alg[i] < n, "algebraic unknown %d outside 0 ... %d", alg[i], n - 1);
  for (i = 0; i < npos; ++i)
    NEED(pos[i] >= 0 && pos[i] < n && vel[i] >= 0 && vel[i] < n,
         "position %d / velocity %d outside 0 ... %d", pos[i], vel[i], n - 1);
  if (pattern_problem(sp, n, lband >= 0, lband, uband, why, len)) return NULL;
  MADE(d, (OneStep *)calloc(1, sizeof(OneStep)));
  d->n = n;
  d->np = np;
  d->banded = lband >= 0;
  d->method = method;
  d->nalg = nalg;
  d->npos = npos;
  d->rtol = rtol;
  d->step = step > 0 ? step : 0.0;
  d->h = step > 0 ? step : OS_H_FIRST;
  d->jcall = -10; /* no Newton matrix evaluated yet */
  d->refactor = 1;
  d->maxsteps = maxsteps;
  for (i = 0; i < 3; ++i) d->c[i] = coef[i];
  d->colind = sp + 2;
  d->row = sp + 2 + n + 1;
  CALL(SUNContext_Create(0, &d->ctx));
  CALL(SUNContext_ClearErrHandlers(d->ctx));
  HELPED(work_alloc(&d->g));
  MADE(d->p, (double *)calloc(np + 1, sizeof(double)));
  MADE(d->J, (double *)calloc(d->colind[n] + 1, sizeof(double)));
  MADE(d->J0, (double *)calloc(d->colind[n] + 1, sizeof(double)));
  MADE(d->Jv, (double *)calloc(d->colind[n] + 1, sizeof(double)));
  MADE(d->Jy, (double *)calloc(d->colind[n] + 1, sizeof(double)));
  MADE(d->Jyp, (double *)calloc(d->colind[n] + 1, sizeof(double)));
  MADE(d->isalg, (int *)calloc(n, sizeof(int)));
  MADE(d->alg, (int *)calloc(nalg + 1, sizeof(int)));
  MADE(d->pos, (int *)calloc(npos + 1, sizeof(int)));
  MADE(d->vel, (int *)calloc(npos + 1, sizeof(int)));
  if (nalg) memcpy(d->alg, alg, nalg * sizeof(int));
  for (i = 0; i < nalg; ++i) d->isalg[alg[i]] = 1;
  if (npos) memcpy(d->pos, pos, npos * sizeof(int));
  if (npos) memcpy(d->vel, vel, npos * sizeof(int));
  MADE(d->atol, (double *)calloc(n, sizeof(double)));
  memcpy(d->atol, atol, n * sizeof(double));
#define VEC(name) MADE(d->name, (double *)calloc(n, sizeof(double)))
  VEC(yn); VEC(ypn); VEC(y); VEC(yp); VEC(yg); VEC(ypg); VEC(w); VEC(a); VEC(bb); VEC(y0);
  VEC(ev); VEC(evp); VEC(F); VEC(yg_prev); VEC(yj); VEC(ypj); VEC(ys); VEC(yps); VEC(ygs);
#undef VEC
  MADE(d->x, N_VNew_Serial(n, d->ctx));
  MADE(d->b, N_VNew_Serial(n, d->ctx));
  HELPED(lu_alloc(d->ctx, d->x, n, d->banded, lband, uband, &d->A, &d->LS));
  HELPED(lu_alloc(d->ctx, d->x, n, d->banded, lband, uband, &d->Az, &d->LSz));
  CALL(SUNLinSolInitialize(d->LS));
  CALL(SUNLinSolInitialize(d->LSz));
  HELPED(red_alloc(d));
  if (d->red) CALL(SUNLinSolInitialize(d->LSr));
  if (method == OS_BATHE && !(step > 0) && dslot >= 0 && npos > 0) {
    HELPED(damped_alloc(d, dslot, horizon));
    CALL(SUNLinSolInitialize(d->LSf));
  }
  return d;
}
#undef DRIVER_FREE
#undef HELPED
#undef CALL
#undef MADE
#undef NEED

/* Whether the consistency matrix is constant (ImplicitDae.z_exact: F affine in z with constant
   coefficients), so that ancf_onestep_consistent takes one Newton step, not a second residual
   to confirm it: 0 or OS_ILL_INPUT for an exact other than 0 or 1 */
int ancf_onestep_set_z_exact(void *h, int exact) {
  if (exact != 0 && exact != 1) return OS_ILL_INPUT;
  ((OneStep *)h)->z_exact = exact;
  return 0;
}

/* The step the controller plans next (s), and setting it: what a restart keeps (init) */
double ancf_onestep_get_h(void *h) { return ((OneStep *)h)->h; }
int ancf_onestep_set_h(void *h, double value) {
  if (!(value > 0.0) || !isfinite(value)) return OS_ILL_INPUT;
  ((OneStep *)h)->h = value;
  return 0;
}

int ancf_onestep_set_p(void *h, const double *p, int np) {
  OneStep *d = (OneStep *)h;
  if (np != d->np) return -1;
  memcpy(d->p, p, np * sizeof(double));
  return 0;
}

/* (Re)start at t0 from consistent y0, yp0: nothing else is kept but the step size (a state
   capture carries it: ancf_onestep_get_h), so that a restart from a state repeats the run */
int ancf_onestep_init(void *h, double t0, const double *y0, const double *yp0) {
  OneStep *d = (OneStep *)h;
  int i;
  d->t = t0;
  d->z_ready = 0;
  d->after = 0;
  d->hchange = 0.0;
  d->jump = 0;
  d->rate_known = 0;
  d->taken = 0;
  memcpy(d->yn, y0, d->n * sizeof(double));
  memcpy(d->ypn, yp0, d->n * sizeof(double));
  for (i = 0; i < d->nalg; ++i) d->ypn[d->alg[i]] = 0.0;
  d->refactor = 1;
  d->h_prev = 0.0;
  d->ts = t0;
  return 0;
}

/* (y, yp) at t inside the last accepted step [ts, t_n] (onestep_dense.py): the cubic Hermite
   of y, y' at its ends for the differential unknowns, the quadratic through y_s, y_g, y_n for
   the algebraic ones (their y' 0) */
static void os_dense(const OneStep *d, double t, double *y, double *yp) {
  double H = d->t - d->ts, s = (t - d->ts) / H, g = d->c[0];
  double h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s), h10 = s * (1.0 - s) * (1.0 - s);
  double h01 = s * s * (3.0 - 2.0 * s), h11 = s * s * (s - 1.0);
  double d00 = 6.0 * s * (s - 1.0), d10 = (1.0 - s) * (1.0 - 3.0 * s), d11 = s * (3.0 * s - 2.0);
  double l0 = (s - g) * (s - 1.0) / g, lg = s * (s - 1.0) / (g * (g - 1.0));
  double l1 = s * (s - g) / (1.0 - g);
  int i;
  for (i = 0; i < d->n; ++i) {
    if (d->isalg[i]) {
      y[i] = l0 * d->ys[i] + lg * d->yg_prev[i] + l1 * d->yn[i];
      yp[i] = 0.0;
    } else {
      y[i] = h00 * d->ys[i] + h10 * H * d->yps[i] + h01 * d->yn[i] + h11 * H * d->ypn[i];
      yp[i] = (d00 * (d->ys[i] - d->yn[i])) / H + d10 * d->yps[i] + d11 * d->ypn[i];
    }
  }
}

/* Back to the last step's start and on to tout exactly, with the parameters set now: the
   state at tout a non-landing solve interpolated, now on the integrator's own path (before an
   input change there). 0 or a flag; OS_ILL_INPUT for a tout outside the last step. */
static int os_rewind(OneStep *d, double tout) {
  long taken = 0;
  int flag;
  if (d->t <= tout) return 0;
  if (tout < d->ts) return OS_ILL_INPUT;
  d->t = d->ts;
  d->h_prev = d->hps;
  memcpy(d->yn, d->ys, d->n * sizeof(double));
  memcpy(d->ypn, d->yps, d->n * sizeof(double));
  if (d->method == OS_BATHE) memcpy(d->yg_prev, d->ygs, d->n * sizeof(double));
  while (d->t < tout) {
    if (taken++ == d->maxsteps) return OS_TOO_MUCH_WORK;
    if ((flag = os_one_step(d, tout)) < 0) return flag;
  }
  return 0;
}

/* Step to tout. land (or generalized-alpha, whose y' is a pseudo-derivative no interpolant
   can use): the last step is shortened to end on tout exactly; else Bathe steps past it at
   its own step and y, yp are interpolated (os_dense). *tret = tout. */
int ancf_onestep_solve(void *h, double tout, int land, double *tret, double *y, double *yp) {
  OneStep *d = (OneStep *)h;
  long taken = 0;
  int flag = 0, lands = land || d->method != OS_BATHE;
  if (d->t > tout && (lands || tout < d->ts)) flag = os_rewind(d, tout);
  while (flag >= 0 && d->t < tout) {
    if (taken == d->maxsteps) {
      flag = OS_TOO_MUCH_WORK;
      break;
    }
    flag = os_one_step(d, lands ? tout : INFINITY);
    if (flag < 0) break;
    taken++;
  }
  d->jump = 0;
  d->calls++;
  *tret = d->t;
  if (flag >= 0 && d->t > tout) {
    os_dense(d, tout, y, yp);
    *tret = tout;
  } else {
    memcpy(y, d->yn, d->n * sizeof(double));
    memcpy(yp, d->ypn, d->n * sizeof(double));
  }
  return flag < 0 ? flag : 0;
}

/* ancf_onestep_solve's state at tout on the integrator's path (os_rewind) into y, yp, for an
   input change at tout after a solve that stepped past it; 0 or a flag */
int ancf_onestep_rewind(void *h, double tout, double *y, double *yp) {
  OneStep *d = (OneStep *)h;
  int flag = os_rewind(d, tout);
  memcpy(y, d->yn, d->n * sizeof(double));
  memcpy(yp, d->ypn, d->n * sizeof(double));
  return flag;
}

/* The consistency matrix at (t, y, yp) factored into Az/LSz: its differential columns
   dF/dy' = J(1) - J(0), its algebraic ones dF/dy = J(0); 0 or OS_LSETUP_FAIL */
static int os_factor_z(OneStep *d, double t, const double *y, const double *yp) {
  long k;
  int j;
  d->targ = t;
  d->g.arg[0] = &d->targ;
  d->g.arg[1] = y;
  d->g.arg[2] = yp;
  d->g.arg[3] = d->p;
  d->g.arg[4] = &d->cjarg;
  d->cjarg = 0.0;
  d->g.res[0] = d->J0;
  if (ancf_implicit_newton(d->g.arg, d->g.res, d->g.iw, d->g.work, 0)) return OS_LSETUP_FAIL;
  d->cjarg = 1.0;
  d->g.res[0] = d->J; /* J's values are only the scratch of os_factor: its LU is in A */
  if (ancf_implicit_newton(d->g.arg, d->g.res, d->g.iw, d->g.work, 0)) return OS_LSETUP_FAIL;
  d->counts[6]++;
  for (j = 0; j < d->n; ++j) /* dF/dy' = J(1) - J(0) in the differential columns, J(0) else */
    for (k = d->colind[j]; k < d->colind[j + 1]; ++k) {
      d->J[k] = d->isalg[j] ? d->J0[k] : d->J[k] - d->J0[k];
      if (!isfinite(d->J[k])) return OS_LSETUP_FAIL;
    }
  SUNMatZero(d->Az);
  scatter(d->Az, d->n, d->banded, d->colind, d->row, d->J);
  if (SUNLinSolSetup(d->LSz, d->Az) != 0) return OS_LSETUP_FAIL;
  d->z_ready = 1;
  return 0;
}

/* Newton on z with the factored consistency matrix, y and yp in place: 0 converged, 1 not
   (PythonOneStep._z_newton) */
static int os_z_newton(OneStep *d, double t, double *y, double *yp) {
  double *delta = N_VGetArrayPointer(d->x), norm, old = 0.0, rate;
  int i, k;
  for (k = 0; k < OS_MAX_ITERS; ++k) {
    if (os_residual(d, t, y, yp)) return 1;
    memcpy(N_VGetArrayPointer(d->b), d->F, d->n * sizeof(double));
    if (SUNLinSolSolve(d->LSz, d->Az, d->x, d->b, 0.0) != 0) return 1;
    for (i = 0, norm = 0.0; i < d->n; ++i) {
      double *z = d->isalg[i] ? &y[i] : &yp[i], w = 1.0 / (d->rtol * fabs(*z) + d->atol[i]);
      *z -= delta[i];
      norm += delta[i] * w * delta[i] * w;
    }
    norm = sqrt(norm / d->n);
    if (k == 0) {
      old = norm;
      if (norm <= 1e-4 * OS_NEWTON_TOL || d->z_exact) return 0;
      continue;
    }
    rate = pow(norm / old, 1.0 / k);
    if (rate > OS_RATE_MAX) return 1;
    if (rate / (1.0 - rate) * norm <= OS_NEWTON_TOL) {
      if (rate > OS_RATE_REFACTOR) d->z_ready = 0;
      return 0;
    }
  }
  return 1;
}

/* y' of the differential unknowns and y of the algebraic ones consistent with F at (t, y, yp)
   for the parameters set last, the other entries of y kept (an input change: positions and
   velocities do not jump); y, yp in place, and the driver goes on from them at t with its
   Newton matrix and predictors, its Newton rate measured again (onestep_consistent.py). The
   consistency matrix is reused from an earlier change while Newton contracts with it,
   refactored when it does not.
   0, OS_LSETUP_FAIL (singular: the GGL form's constraint rows hold no z) or OS_CONV_FAIL. */
int ancf_onestep_consistent(void *h, double t, double *y, double *yp) {
  OneStep *d = (OneStep *)h;
  int i, attempt, fresh, flag;
  for (i = 0; i < d->nalg; ++i) yp[d->alg[i]] = 0.0;
  memcpy(d->ev, y, d->n * sizeof(double));
  memcpy(d->evp, yp, d->n * sizeof(double));
  for (attempt = 0; attempt < 2; ++attempt) {
    fresh = !d->z_ready;
    if (fresh && (flag = os_factor_z(d, t, y, yp)) != 0) return flag;
    if (!os_z_newton(d, t, y, yp)) break;
    if (fresh) return OS_CONV_FAIL;
    d->z_ready = 0;
    memcpy(y, d->ev, d->n * sizeof(double));
    memcpy(yp, d->evp, d->n * sizeof(double));
  }
  if (attempt == 2) return OS_CONV_FAIL;
  d->rate_known = 0; /* the jump's error is not the one the Newton rate was measured on */
  d->jump = 1;
  d->after = 1;
  d->t = t;
  memcpy(d->yn, y, d->n * sizeof(double));
  memcpy(d->ypn, yp, d->n * sizeof(double));
  return 0;
}

/* nsteps, nfevals, nlinsetups (factorisations), netfails, nncfails, nniters, ncsetups,
   njevals (Newton matrix evaluations) since the driver was made */
void ancf_onestep_stats(void *h, long *out) {
  OneStep *d = (OneStep *)h;
  memcpy(out, d->counts, sizeof(d->counts));
}

void ancf_onestep_free(void *h) {
  OneStep *d = (OneStep *)h;
  if (!d) return;
  if (d->LS) SUNLinSolFree(d->LS);
  if (d->A) SUNMatDestroy(d->A);
  if (d->LSz) SUNLinSolFree(d->LSz);
  if (d->Az) SUNMatDestroy(d->Az);
  if (d->x) N_VDestroy(d->x);
  if (d->b) N_VDestroy(d->b);
  if (d->ctx) SUNContext_Free(&d->ctx);
  work_free(&d->g);
  free(d->p); free(d->J);
  free(d->J0); free(d->isalg); free(d->alg); free(d->pos); free(d->vel); free(d->atol);
  free(d->yn); free(d->ypn); free(d->y); free(d->yp); free(d->yg); free(d->ypg); free(d->w);
  free(d->a); free(d->bb); free(d->y0); free(d->ev); free(d->evp); free(d->F); free(d->yg_prev);
  free(d->Jv); free(d->Jy); free(d->Jyp); free(d->yj); free(d->ypj);
  free(d->ys); free(d->yps); free(d->ygs);
  if (d->LSf) SUNLinSolFree(d->LSf);
  if (d->Af) SUNMatDestroy(d->Af);
  if (d->xf) N_VDestroy(d->xf);
  if (d->bf) N_VDestroy(d->bf);
  free(d->dk); free(d->di); free(d->dj); free(d->Md); free(d->Dd);
  if (d->LSr) SUNLinSolFree(d->LSr);
  if (d->Ar) SUNMatDestroy(d->Ar);
  if (d->xr) N_VDestroy(d->xr);
  if (d->br) N_VDestroy(d->br);
  free(d->keep); free(d->redof); free(d->velr); free(d->ka); free(d->kb); free(d->av);
  free(d->bv); free(d->rdk); free(d->rdi); free(d->rdj); free(d->rek); free(d->rer);
  free(d->rei); free(d->coef); free(d->epos); free(d->rptr); free(d->rpiv); free(d->rinv);
  free(d);
}
