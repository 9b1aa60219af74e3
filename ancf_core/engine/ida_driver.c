/* A persistent SUNDIALS IDA (or CVODE, for an explicit ODE) on a compiled model: the C half of
   ancf_core/stepper.py.

   Appended to the C that CasADi generates for RESIDUAL and NEWTON (ancf_core/stepper.py) and
   linked against the SUNDIALS libraries that scikit-sundae ships, so that IDA calls the model's
   residual and Newton matrix without passing through Python: a communication step is one call
   of ancf_ida_solve. The SUNDIALS declarations below are those of its public headers (7.x, double
   precision, 32-bit indices, no MPI: scikit-sundae's build); scikit-sundae ships no headers, so
   ancf_core/sundials.py probes the loaded libraries for exactly that (sundials_abi) before
   anything here is compiled or called. ancf_ida_create returns NULL and says why; the other
   functions return a SUNDIALS flag (>= 0 success). */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef double sunrealtype;
typedef int sunindextype;
typedef int SUNComm;
typedef struct _generic_N_Vector *N_Vector;
typedef struct _generic_SUNMatrix *SUNMatrix;
typedef struct _generic_SUNLinearSolver *SUNLinearSolver;
typedef struct SUNContext_ *SUNContext;
typedef int (*IDAResFn)(sunrealtype, N_Vector, N_Vector, N_Vector, void *);
typedef int (*IDALsJacFn)(sunrealtype, sunrealtype, N_Vector, N_Vector, N_Vector, SUNMatrix,
                          void *, N_Vector, N_Vector, N_Vector);

int SUNContext_Create(SUNComm comm, SUNContext *ctx);
int SUNContext_Free(SUNContext *ctx);
int SUNContext_ClearErrHandlers(SUNContext ctx);
N_Vector N_VNew_Serial(sunindextype n, SUNContext ctx);
void N_VDestroy(N_Vector v);
sunrealtype *N_VGetArrayPointer(N_Vector v);
SUNMatrix SUNBandMatrix(sunindextype n, sunindextype mu, sunindextype ml, SUNContext ctx);
sunrealtype *SUNBandMatrix_Column(SUNMatrix A, sunindextype j);
SUNMatrix SUNDenseMatrix(sunindextype m, sunindextype n, SUNContext ctx);
sunrealtype *SUNDenseMatrix_Column(SUNMatrix A, sunindextype j);
void SUNMatDestroy(SUNMatrix A);
SUNLinearSolver SUNLinSol_Band(N_Vector y, SUNMatrix A, SUNContext ctx);
SUNLinearSolver SUNLinSol_Dense(N_Vector y, SUNMatrix A, SUNContext ctx);
int SUNLinSolFree(SUNLinearSolver S);
void *IDACreate(SUNContext ctx);
int IDAInit(void *mem, IDAResFn res, sunrealtype t0, N_Vector yy0, N_Vector yp0);
int IDAReInit(void *mem, sunrealtype t0, N_Vector yy0, N_Vector yp0);
int IDASVtolerances(void *mem, sunrealtype reltol, N_Vector abstol);
int IDASetLinearSolver(void *mem, SUNLinearSolver LS, SUNMatrix A);
int IDASetJacFn(void *mem, IDALsJacFn jac);
int IDASetUserData(void *mem, void *user_data);
int IDASetId(void *mem, N_Vector id);
int IDASetMaxOrd(void *mem, int maxord);
int IDASetMaxNumSteps(void *mem, long int mxsteps);
int IDASetStopTime(void *mem, sunrealtype tstop);
int IDAClearStopTime(void *mem);
int IDASolve(void *mem, sunrealtype tout, sunrealtype *tret, N_Vector yret, N_Vector ypret,
             int itask);
int IDAGetNumSteps(void *mem, long int *n);
int IDAGetNumResEvals(void *mem, long int *n);
int IDAGetNumLinSolvSetups(void *mem, long int *n);
int IDAGetNumErrTestFails(void *mem, long int *n);
int IDAGetNumNonlinSolvConvFails(void *mem, long int *n);
void IDAFree(void **mem);
typedef int (*CVRhsFn)(sunrealtype, N_Vector, N_Vector, void *);
typedef int (*CVLsJacFn)(sunrealtype, N_Vector, N_Vector, SUNMatrix, void *, N_Vector, N_Vector,
                         N_Vector);
void *CVodeCreate(int lmm, SUNContext ctx);
int CVodeInit(void *mem, CVRhsFn f, sunrealtype t0, N_Vector y0);
int CVodeReInit(void *mem, sunrealtype t0, N_Vector y0);
int CVodeSVtolerances(void *mem, sunrealtype reltol, N_Vector abstol);
int CVodeSetLinearSolver(void *mem, SUNLinearSolver LS, SUNMatrix A);
int CVodeSetJacFn(void *mem, CVLsJacFn jac);
int CVodeSetUserData(void *mem, void *user_data);
int CVodeSetMaxOrd(void *mem, int maxord);
int CVodeSetMaxNumSteps(void *mem, long int mxsteps);
int CVodeSetStopTime(void *mem, sunrealtype tstop);
int CVodeClearStopTime(void *mem);
int CVode(void *mem, sunrealtype tout, N_Vector yout, sunrealtype *tret, int itask);
int CVodeGetDky(void *mem, sunrealtype t, int k, N_Vector dky);
int CVodeGetNumSteps(void *mem, long int *n);
int CVodeGetNumRhsEvals(void *mem, long int *n);
int CVodeGetNumLinSolvSetups(void *mem, long int *n);
int CVodeGetNumErrTestFails(void *mem, long int *n);
int CVodeGetNumNonlinSolvConvFails(void *mem, long int *n);
void CVodeFree(void **mem);
#define CV_BDF 2

#define IDA_NORMAL 1

/* the two Functions CasADi generated above, in its calling convention */
int ancf_implicit_residual(const casadi_real **arg, casadi_real **res, casadi_int *iw,
                           casadi_real *w, int mem);
int ancf_implicit_residual_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                                casadi_int *sz_w);
int ancf_implicit_newton(const casadi_real **arg, casadi_real **res, casadi_int *iw,
                         casadi_real *w, int mem);
int ancf_implicit_newton_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                              casadi_int *sz_w);
const casadi_int *ancf_implicit_newton_sparsity_out(casadi_int i);
const casadi_int *ancf_implicit_residual_sparsity_in(casadi_int i);

/* The generated functions' argument and work buffers, sized for the larger of RESIDUAL's and
   NEWTON's needs: both are called through the same buffers. Shared with onestep_driver.c,
   which is appended after this file, as are work_alloc, lu_alloc, scatter, pattern_problem
   and the create functions' NEED, MADE and CALL. */
typedef struct {
  const casadi_real **arg;
  casadi_real **res;
  casadi_int *iw;
  casadi_real *work;
} Work;

void ancf_ida_free(void *h);

typedef struct {
  SUNContext ctx;
  void *mem;
  N_Vector y, yp, atol, id;
  SUNMatrix A;
  SUNLinearSolver LS;
  int n, np, banded, explicit;
  double t, cj;  /* argument buffers of the generated functions */
  double *p, *J;
  Work g; /* the generated functions' buffers */
  const casadi_int *colind, *row;
} Driver;

static int residual(sunrealtype t, N_Vector yy, N_Vector yp, N_Vector rr, void *data) {
  Driver *d = (Driver *)data;
  d->t = t;
  d->g.arg[0] = &d->t;
  d->g.arg[1] = N_VGetArrayPointer(yy);
  d->g.arg[2] = N_VGetArrayPointer(yp);
  d->g.arg[3] = d->p;
  d->g.res[0] = N_VGetArrayPointer(rr);
  return ancf_implicit_residual(d->g.arg, d->g.res, d->g.iw, d->g.work, 0) ? -1 : 0;
}

/* explicit ODE: the generated functions are (t, x, p) -> x' and (t, x, p) -> dx'/dx */
static int rhs(sunrealtype t, N_Vector x, N_Vector xdot, void *data) {
  Driver *d = (Driver *)data;
  d->t = t;
  d->g.arg[0] = &d->t;
  d->g.arg[1] = N_VGetArrayPointer(x);
  d->g.arg[2] = d->p;
  d->g.res[0] = N_VGetArrayPointer(xdot);
  return ancf_implicit_residual(d->g.arg, d->g.res, d->g.iw, d->g.work, 0) ? -1 : 0;
}

/* The compiled Newton matrix's entries J (pattern colind, row of an n x n matrix) into
   SUNDIALS' band or dense matrix A. Every entry's row lies in the band (or the matrix): the
   create functions refused the driver otherwise (pattern_problem), and the pattern is a
   constant of the library, so the bounds are checked once there rather than at every call. */
static void scatter(SUNMatrix A, int n, int banded, const casadi_int *colind,
                    const casadi_int *row, const double *J) {
  int j;
  casadi_int k;
  for (j = 0; j < n; ++j) {
    sunrealtype *col = banded ? SUNBandMatrix_Column(A, j) : SUNDenseMatrix_Column(A, j);
    for (k = colind[j]; k < colind[j + 1]; ++k) col[banded ? row[k] - j : row[k]] = J[k];
  }
}

static int ode_jacobian(sunrealtype t, N_Vector x, N_Vector fx, SUNMatrix A, void *data,
                        N_Vector t1, N_Vector t2, N_Vector t3) {
  Driver *d = (Driver *)data;
  (void)fx, (void)t1, (void)t2, (void)t3; /* CVODE's work vectors: not needed */
  d->t = t;
  d->g.arg[0] = &d->t;
  d->g.arg[1] = N_VGetArrayPointer(x);
  d->g.arg[2] = d->p;
  d->g.res[0] = d->J;
  if (ancf_implicit_newton(d->g.arg, d->g.res, d->g.iw, d->g.work, 0)) return -1;
  scatter(A, d->n, d->banded, d->colind, d->row, d->J); /* CVODE zeroed A */
  return 0;
}

static int newton(sunrealtype t, sunrealtype cj, N_Vector yy, N_Vector yp, N_Vector rr,
                  SUNMatrix A, void *data, N_Vector t1, N_Vector t2, N_Vector t3) {
  Driver *d = (Driver *)data;
  (void)rr, (void)t1, (void)t2, (void)t3; /* IDA's work vectors: not needed */
  d->t = t;
  d->cj = cj;
  d->g.arg[0] = &d->t;
  d->g.arg[1] = N_VGetArrayPointer(yy);
  d->g.arg[2] = N_VGetArrayPointer(yp);
  d->g.arg[3] = d->p;
  d->g.arg[4] = &d->cj;
  d->g.res[0] = d->J;
  if (ancf_implicit_newton(d->g.arg, d->g.res, d->g.iw, d->g.work, 0)) return -1;
  scatter(A, d->n, d->banded, d->colind, d->row, d->J); /* IDA zeroed A */
  return 0;
}

/* Rows of the compiled Newton matrix: the number of unknowns this library was generated for. */
int ancf_ida_size(void) { return (int)ancf_implicit_newton_sparsity_out(0)[0]; }

/* Entries of a CasADi sparsity pattern: [nrow, ncol, colind[ncol + 1], row[nnz]], or [nrow,
   ncol, 1] for a dense one (colind[0] is 0 in the long form, so a 1 there marks the short). */
static long nnz_of(const casadi_int *sp) {
  return sp[2] == 1 ? (long)(sp[0] * sp[1]) : (long)sp[2 + sp[1]];
}

/* Nonzero, with the reason in why, when the Newton matrix's pattern cannot be scattered into an
   n x n matrix (banded: rows j - uband ... j + lband of column j, what SUNBandMatrix_Column
   addresses). Checked once by each create function, not in scatter: the pattern is a constant
   of the code. */
static int pattern_problem(const casadi_int *sp, int n, int banded, int lband, int uband,
                           char *why, int len) {
  const casadi_int *colind = sp + 2, *row = sp + 2 + n + 1;
  casadi_int j, k;
  if (sp[0] != n || sp[1] != n) {
    snprintf(why, (size_t)len, "the library's Newton matrix is %lld x %lld, the driver was asked "
             "for %d unknowns", (long long)sp[0], (long long)sp[1], n);
    return 1;
  }
  if (sp[2] == 1) {
    snprintf(why, (size_t)len, "the library's Newton matrix is stored dense, not as the column "
             "pattern the driver scatters");
    return 1;
  }
  if (banded && (lband >= n || uband < 0 || uband >= n)) {
    snprintf(why, (size_t)len, "band (%d lower, %d upper): each must lie in 0 ... %d for %d "
             "unknowns", lband, uband, n - 1, n);
    return 1;
  }
  for (j = 0; j < n; ++j) {
    if (colind[j + 1] < colind[j]) {
      snprintf(why, (size_t)len, "the Newton matrix's pattern is corrupt at column %lld",
               (long long)j);
      return 1;
    }
    for (k = colind[j]; k < colind[j + 1]; ++k)
      if (row[k] < 0 || row[k] >= n) {
        snprintf(why, (size_t)len, "Newton matrix entry (%lld, %lld) outside the %d x %d matrix",
                 (long long)row[k], (long long)j, n, n);
        return 1;
      } else if (banded && (row[k] > j + lband || row[k] < j - uband)) {
        snprintf(why, (size_t)len, "Newton matrix entry (%lld, %lld) outside the band (%d lower, "
                 "%d upper)", (long long)row[k], (long long)j, lband, uband);
        return 1;
      }
  }
  return 0;
}

/* The buffers of w; NULL, or the allocation that failed (work_free releases what was made). */
static const char *work_alloc(Work *w) {
  casadi_int sz[2][4];
  int i;
  ancf_implicit_residual_work(&sz[0][0], &sz[0][1], &sz[0][2], &sz[0][3]);
  ancf_implicit_newton_work(&sz[1][0], &sz[1][1], &sz[1][2], &sz[1][3]);
  for (i = 0; i < 4; ++i) sz[0][i] = sz[0][i] > sz[1][i] ? sz[0][i] : sz[1][i];
  if (!(w->arg = (const casadi_real **)calloc(sz[0][0] + 1, sizeof(casadi_real *))))
    return "calloc of the argument pointers";
  if (!(w->res = (casadi_real **)calloc(sz[0][1] + 1, sizeof(casadi_real *))))
    return "calloc of the result pointers";
  if (!(w->iw = (casadi_int *)calloc(sz[0][2] + 1, sizeof(casadi_int))))
    return "calloc of the integer work";
  if (!(w->work = (casadi_real *)calloc(sz[0][3] + 1, sizeof(casadi_real))))
    return "calloc of the real work";
  return NULL;
}

static void work_free(Work *w) {
  free(w->arg);
  free(w->res);
  free(w->iw);
  free(w->work);
}

/* An n x n band (banded: lband lower, uband upper diagonals) or dense matrix *A and its LU
   solver *LS on the template vector x; NULL, or the call that gave NULL. */
static const char *lu_alloc(SUNContext ctx, N_Vector x, int n, int banded, int lband, int uband,
                            SUNMatrix *A, SUNLinearSolver *LS) {
  *A = banded ? SUNBandMatrix(n, uband, lband, ctx) : SUNDenseMatrix(n, n, ctx);
  if (!*A) return banded ? "SUNBandMatrix" : "SUNDenseMatrix";
  *LS = banded ? SUNLinSol_Band(x, *A, ctx) : SUNLinSol_Dense(x, *A, ctx);
  if (!*LS) return banded ? "SUNLinSol_Band" : "SUNLinSol_Dense";
  return NULL;
}

/* Every failure of a create function: what failed into why, everything made so far freed by
   DRIVER_FREE(d), which each create function defines for its handle. */
#define NEED(ok, ...)                                \
  do {                                               \
    if (!(ok)) {                                     \
      snprintf(why, (size_t)len, __VA_ARGS__);       \
      DRIVER_FREE(d);                                \
      return NULL;                                   \
    }                                                \
  } while (0)
#define MADE(pointer, call) \
  NEED(((pointer) = (call)) != NULL, "%s gave NULL (out of memory)", #call)
#define CALL(call)                                                    \
  do {                                                                \
    int flag_ = (call);                                               \
    NEED(flag_ == 0, "%s returned SUNDIALS flag %d", #call, flag_);   \
  } while (0)
/* a helper that returns NULL or the name of the call that failed (work_alloc, lu_alloc) */
#define HELPED(call)                                                  \
  do {                                                                \
    const char *failed_ = (call);                                     \
    NEED(failed_ == NULL, "%s gave NULL (out of memory)", failed_);   \
  } while (0)

#define DRIVER_FREE ancf_ida_free
/* A driver for n unknowns; lband < 0: dense Newton matrix; explicit: CVODE on x' = f(x) (id
   unused); np: entries of the parameter vector. NULL on failure, with the failed call or the
   refused argument in why (len bytes, always terminated). */
void *ancf_ida_create(int n, int lband, int uband, double rtol, const double *atol,
                      const double *id, int maxord, long maxsteps, int np, int explicit,
                      char *why, int len) {
  const casadi_int *sp = ancf_implicit_newton_sparsity_out(0);
  long np_model = nnz_of(ancf_implicit_residual_sparsity_in(explicit ? 2 : 3));
  Driver *d = NULL;
  if (!why || len < 0) len = 0; /* snprintf writes nothing into a 0-byte buffer */
  if (len > 0) why[0] = 0;
  NEED(n > 0 && atol && id, "n = %d unknowns, atol %s, id %s: expected n > 0 and both arrays", n,
       atol ? "given" : "NULL", id ? "given" : "NULL");
  NEED(np == np_model, "the library's model has %ld parameters, the driver was given %d",
       np_model, np);
  if (pattern_problem(sp, n, lband >= 0, lband, uband, why, len)) return NULL;
  MADE(d, (Driver *)calloc(1, sizeof(Driver)));
  d->n = n;
  d->np = np;
  d->banded = lband >= 0;
  d->explicit = explicit;
  d->colind = sp + 2;
  d->row = sp + 2 + n + 1;
  CALL(SUNContext_Create(0, &d->ctx));
  CALL(SUNContext_ClearErrHandlers(d->ctx)); /* failures come back as flags, not stderr text */
  HELPED(work_alloc(&d->g));
  MADE(d->p, (double *)calloc(np + 1, sizeof(double)));
  MADE(d->J, (double *)calloc(d->colind[n] + 1, sizeof(double)));
  MADE(d->y, N_VNew_Serial(n, d->ctx));
  MADE(d->yp, N_VNew_Serial(n, d->ctx));
  MADE(d->atol, N_VNew_Serial(n, d->ctx));
  MADE(d->id, N_VNew_Serial(n, d->ctx));
  memcpy(N_VGetArrayPointer(d->atol), atol, n * sizeof(double));
  memcpy(N_VGetArrayPointer(d->id), id, n * sizeof(double));
  HELPED(lu_alloc(d->ctx, d->y, n, d->banded, lband, uband, &d->A, &d->LS));
  if (explicit) {
    MADE(d->mem, CVodeCreate(CV_BDF, d->ctx));
    CALL(CVodeInit(d->mem, rhs, 0.0, d->y));
    CALL(CVodeSVtolerances(d->mem, rtol, d->atol));
    CALL(CVodeSetLinearSolver(d->mem, d->LS, d->A));
    CALL(CVodeSetJacFn(d->mem, ode_jacobian));
    CALL(CVodeSetUserData(d->mem, d));
    CALL(CVodeSetMaxOrd(d->mem, maxord));
    CALL(CVodeSetMaxNumSteps(d->mem, maxsteps));
    return d;
  }
  MADE(d->mem, IDACreate(d->ctx));
  CALL(IDAInit(d->mem, residual, 0.0, d->y, d->yp));
  CALL(IDASVtolerances(d->mem, rtol, d->atol));
  CALL(IDASetLinearSolver(d->mem, d->LS, d->A));
  CALL(IDASetJacFn(d->mem, newton));
  CALL(IDASetUserData(d->mem, d));
  CALL(IDASetId(d->mem, d->id));
  CALL(IDASetMaxOrd(d->mem, maxord));
  CALL(IDASetMaxNumSteps(d->mem, maxsteps));
  return d;
}
#undef DRIVER_FREE

/* The inputs p (all entries of the model's parameter vector) from now on; -1 (nothing copied)
   when np is not the driver's count. */
int ancf_ida_set_p(void *h, const double *p, int np) {
  Driver *d = (Driver *)h;
  if (np != d->np) return -1;
  memcpy(d->p, p, np * sizeof(double));
  return 0;
}

/* (Re)start at t0 from consistent y0, yp0: order 1, IDA's own first step. */
int ancf_ida_init(void *h, double t0, const double *y0, const double *yp0) {
  Driver *d = (Driver *)h;
  memcpy(N_VGetArrayPointer(d->y), y0, d->n * sizeof(double));
  memcpy(N_VGetArrayPointer(d->yp), yp0, d->n * sizeof(double));
  return d->explicit ? CVodeReInit(d->mem, t0, d->y) : IDAReInit(d->mem, t0, d->y, d->yp);
}

/* Advance to tout (interpolated when IDA stepped past it); land exactly on tout if land != 0.
   y, yp receive the solution at the returned time *tret. */
int ancf_ida_solve(void *h, double tout, int land, double *tret, double *y, double *yp) {
  Driver *d = (Driver *)h;
  int flag;
  if (d->explicit) {
    if (land) CVodeSetStopTime(d->mem, tout);
    flag = CVode(d->mem, tout, d->y, tret, IDA_NORMAL);  /* CV_NORMAL == IDA_NORMAL == 1 */
    if (land) CVodeClearStopTime(d->mem);
    if (flag >= 0) CVodeGetDky(d->mem, *tret, 1, d->yp);
  } else {
    if (land) IDASetStopTime(d->mem, tout);
    flag = IDASolve(d->mem, tout, tret, d->y, d->yp, IDA_NORMAL);
    if (land) IDAClearStopTime(d->mem);
  }
  memcpy(y, N_VGetArrayPointer(d->y), d->n * sizeof(double));
  memcpy(yp, N_VGetArrayPointer(d->yp), d->n * sizeof(double));
  return flag;
}

/* Counters since the driver was made: steps, residuals, Newton matrices, error-test and
   convergence failures. */
void ancf_ida_stats(void *h, long *out) {
  Driver *d = (Driver *)h;
  if (d->explicit) {
    CVodeGetNumSteps(d->mem, out);
    CVodeGetNumRhsEvals(d->mem, out + 1);
    CVodeGetNumLinSolvSetups(d->mem, out + 2);
    CVodeGetNumErrTestFails(d->mem, out + 3);
    CVodeGetNumNonlinSolvConvFails(d->mem, out + 4);
    return;
  }
  IDAGetNumSteps(d->mem, out);
  IDAGetNumResEvals(d->mem, out + 1);
  IDAGetNumLinSolvSetups(d->mem, out + 2);
  IDAGetNumErrTestFails(d->mem, out + 3);
  IDAGetNumNonlinSolvConvFails(d->mem, out + 4);
}

/* Frees what a driver holds; also a half-made one (members still NULL), and NULL. */
void ancf_ida_free(void *h) {
  Driver *d = (Driver *)h;
  if (!d) return;
  if (d->mem) {
    if (d->explicit) CVodeFree(&d->mem); else IDAFree(&d->mem);
  }
  if (d->LS) SUNLinSolFree(d->LS);
  if (d->A) SUNMatDestroy(d->A);
  if (d->y) N_VDestroy(d->y);
  if (d->yp) N_VDestroy(d->yp);
  if (d->atol) N_VDestroy(d->atol);
  if (d->id) N_VDestroy(d->id);
  if (d->ctx) SUNContext_Free(&d->ctx);
  work_free(&d->g);
  free(d->p);
  free(d->J);
  free(d);
}
