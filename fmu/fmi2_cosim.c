/* The FMI 2.0 co-simulation layer of a standalone ancf-beam FMU: no Python at the importer.

   Appended by fmu/standalone_code.py after the C CasADi generates for the model (residual,
   Newton matrix, consistent initial values, coordinates, outputs), the engine's drivers
   (ancf_core/engine/ida_driver.c, onestep_driver.c) and the tables of
   fmu/standalone_tables.py (FMU_*, fmu_variables, fmu_rules), and after fmi2Functions.h.

   One instance is a Beam: the FMU's variables by value reference, and the integration state of
   ancf_core.engine.stepper.Stepper (t, y, y', u, whether the next step restarts), which this
   file mirrors call for call: restarts from exactly consistent values (ancf_consistent, the KKT
   system), an input change restarts IDA (the one-step integrators of the index-1 form make y'
   and the multipliers consistent in place, ancf_onestep_consistent), Bathe lands on a
   communication point only after an input change and is taken back onto its own path
   (ancf_onestep_rewind) before a change at a point it stepped past, a state capture is a
   restart point, a failed step going on from memory is retried once from a restart. The
   parameters are checked as the Python FMU checks them (the scene schema's ranges, its
   messages); every failed call and allocation is logged, naming it. No globals: several
   instances in one process share nothing but constants. */

#include <stdarg.h>
#include <stddef.h>

enum { ROLE_U, ROLE_RTOL, ROLE_ATOL, ROLE_ACCURACY, ROLE_FIXED, ROLE_INPUT, ROLE_OUTPUT };
enum { TYPE_REAL, TYPE_INTEGER, TYPE_STRING };
enum { STAGE_INSTANTIATED, STAGE_INITIALISING, STAGE_STEPPING, STAGE_TERMINATED };
#define TEXT_MAX 64     /* bytes of a String variable's value, its terminating 0 included */
#define MESSAGE_MAX 4096
#define STATE_MAGIC "ancfS01"

int ancf_consistent(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
                    int mem);
int ancf_consistent_work(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
int ancf_coordinates(const casadi_real **arg, casadi_real **res, casadi_int *iw,
                     casadi_real *w, int mem);
int ancf_coordinates_work(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
int ancf_outputs(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
                 int mem);
int ancf_outputs_work(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

/* What fmi2GetFMUstate keeps: the variables and the stepper's state (its get_state). */
typedef struct {
  char magic[8], guid[48];
  double real[FMU_NV];
  int integer[FMU_NV];
  char text[FMU_NV][TEXT_MAX];
  int stage, has_stepper, inputs_changed;
  double t, u[FMU_NU], e[FMU_NE], v[FMU_NE];
  double h; /* a one-step integrator's planned step, what a restart keeps (Stepper.get_state) */
  long steps;
} State;

typedef struct {
  fmi2CallbackFunctions cb;
  char name[256];
  int logging, stage, has_stepper, inputs_changed, fresh, u_dirty;
  /* Bathe stepped past t, y interpolated (Stepper._past); an input changed since the last
     step (Stepper._changed): only then does Bathe land on the next communication point */
  int past, changed;
  char failure[MESSAGE_MAX]; /* why initialisation failed ("" when it did not) */
  double real[FMU_NV];
  int integer[FMU_NV];
  char text[FMU_NV][TEXT_MAX];
  double built[FMU_NV]; /* the Real parameters the stepper was built from */
  int built_integer[FMU_NV];
  char built_text[FMU_NV][TEXT_MAX];
  void *driver;
  double t, y[FMU_N], yp[FMU_N], ynew[FMU_N], ypnew[FMU_N], u[FMU_NU], e[FMU_NE], v[FMU_NE];
  double out[FMU_NOUT], zero[FMU_NE];
  long steps, restarts, retries;
  const char *failed; /* the call a failed step failed in, for its message */
  const casadi_real **arg;
  casadi_real **res;
  casadi_int *iw;
  casadi_real *w;
} Beam;

/* ---- messages ------------------------------------------------------------------------------ */

static void say(Beam *b, fmi2Status status, const char *category, const char *format, ...) {
  char text[MESSAGE_MAX], escaped[2 * MESSAGE_MAX];
  int i, k = 0;
  va_list args;
  if (!b->cb.logger || (status == fmi2OK && !b->logging)) return;
  va_start(args, format);
  vsnprintf(text, sizeof text, format, args);
  va_end(args);
  for (i = 0; text[i] && k < (int)sizeof escaped - 2; ++i) { /* the logger's message is a format */
    if (text[i] == '%') escaped[k++] = '%';
    escaped[k++] = text[i];
  }
  escaped[k] = 0;
  b->cb.logger(b->cb.componentEnvironment, b->name, status, category, escaped);
}

static const char *status_category(fmi2Status s) {
  return s == fmi2Error ? "logStatusError" : s == fmi2Discard ? "logStatusDiscard"
       : s == fmi2Warning ? "logStatusWarning" : s == fmi2Fatal ? "logStatusFatal" : "logAll";
}
#define FAIL(b, status, ...)                                  \
  do {                                                        \
    say((b), (status), status_category(status), __VA_ARGS__); \
    return (status);                                          \
  } while (0)

/* A double as Python's repr writes it (the Python FMU's messages show values so): the shortest
   digits that read back, fixed notation for exponents -4 ... 15, else d.ddde+XX. */
static void py_repr(double x, char *out, size_t len) {
  char digits[40], *e;
  int p, exponent;
  if (isnan(x)) { snprintf(out, len, "nan"); return; }
  if (isinf(x)) { snprintf(out, len, x > 0 ? "inf" : "-inf"); return; }
  for (p = 1; p <= 17; ++p) {
    snprintf(digits, sizeof digits, "%.*e", p - 1, x);
    if (strtod(digits, NULL) == x) break;
  }
  e = strchr(digits, 'e');
  exponent = atoi(e + 1);
  if (exponent < -4 || exponent >= 16) {
    char mantissa[40];
    snprintf(mantissa, sizeof mantissa, "%.*s", (int)(e - digits), digits);
    snprintf(out, len, "%se%c%02d", mantissa, exponent < 0 ? '-' : '+', abs(exponent));
    return;
  }
  snprintf(out, len, "%.*f", p - 1 - exponent > 0 ? p - 1 - exponent : 0, x);
  if (!strchr(out, '.')) strncat(out, ".0", len - strlen(out) - 1);
}

static const char *flag_text(int flag) {
  switch (flag) {
    case -1: return "IDA_TOO_MUCH_WORK";
    case -2: return "IDA_TOO_MUCH_ACC";
    case -3: return "IDA_ERR_FAIL";
    case -4: return "IDA_CONV_FAIL";
    case -5: return "IDA_LINIT_FAIL";
    case -6: return "IDA_LSETUP_FAIL";
    case -7: return "IDA_LSOLVE_FAIL";
    case -8: return "IDA_RES_FAIL";
    case -9: return "IDA_REP_RES_ERR";
    case -12: return "IDA_FIRST_RES_FAIL";
    case -14: return "IDA_NO_RECOVERY";
    case -22: return "IDA_ILL_INPUT";
    case -24: return "IDA_BAD_EWT";
    case -26: return "IDA_BAD_T";
    default: return "SUNDIALS flag";
  }
}

/* ---- the generated functions ---------------------------------------------------------------- */

static int work_of(Beam *b) {
  casadi_int sz[3][4], top[4] = {0, 0, 0, 0};
  int i, k;
  ancf_consistent_work(&sz[0][0], &sz[0][1], &sz[0][2], &sz[0][3]);
  ancf_coordinates_work(&sz[1][0], &sz[1][1], &sz[1][2], &sz[1][3]);
  ancf_outputs_work(&sz[2][0], &sz[2][1], &sz[2][2], &sz[2][3]);
  for (k = 0; k < 3; ++k)
    for (i = 0; i < 4; ++i) top[i] = sz[k][i] > top[i] ? sz[k][i] : top[i];
  b->arg = (const casadi_real **)calloc(top[0] + 1, sizeof(casadi_real *));
  b->res = (casadi_real **)calloc(top[1] + 1, sizeof(casadi_real *));
  b->iw = (casadi_int *)calloc(top[2] + 1, sizeof(casadi_int));
  b->w = (casadi_real *)calloc(top[3] + 1, sizeof(casadi_real));
  return b->arg && b->res && b->iw && b->w;
}

/* y, y' exactly consistent at (e, v, t) with u (Stepper._set_coordinates); a restart follows */
static int set_coordinates(Beam *b, const double *e, const double *v) {
  b->arg[0] = e, b->arg[1] = v, b->arg[2] = &b->t, b->arg[3] = b->u;
  b->res[0] = b->y, b->res[1] = b->yp;
  b->fresh = 1;
  return ancf_consistent(b->arg, b->res, b->iw, b->w, 0);
}

/* (e, v) of y at t into b->e, b->v (Stepper.coordinates) */
static int coordinates(Beam *b) {
  b->arg[0] = b->y, b->arg[1] = &b->t, b->arg[2] = b->u;
  b->res[0] = b->e, b->res[1] = b->v;
  return ancf_coordinates(b->arg, b->res, b->iw, b->w, 0);
}

static int restart_here(Beam *b) {
  double e[FMU_NE], v[FMU_NE];
  if (coordinates(b)) return 1;
  memcpy(e, b->e, sizeof e);
  memcpy(v, b->v, sizeof v);
  return set_coordinates(b, e, v);
}

static int evaluate_outputs(Beam *b) {
  if (coordinates(b)) return 1;
  b->arg[0] = b->e, b->arg[1] = b->v, b->arg[2] = &b->t, b->arg[3] = b->u;
  b->res[0] = b->out;
  return ancf_outputs(b->arg, b->res, b->iw, b->w, 0);
}

/* ---- the driver: IDA (or CVODE) or a one-step integrator, chosen at build time --------------- */

static int driver_set_p(Beam *b) {
  return FMU_INTEGRATOR == 0 ? ancf_ida_set_p(b->driver, b->u, FMU_NU)
                             : ancf_onestep_set_p(b->driver, b->u, FMU_NU);
}
static int driver_init(Beam *b) {
  return FMU_INTEGRATOR == 0 ? ancf_ida_init(b->driver, b->t, b->y, b->yp)
                             : ancf_onestep_init(b->driver, b->t, b->y, b->yp);
}
static int driver_solve(Beam *b, double tout, int land) {
  double tret;
  return FMU_INTEGRATOR == 0 ? ancf_ida_solve(b->driver, tout, land, &tret, b->ynew, b->ypnew)
                             : ancf_onestep_solve(b->driver, tout, land, &tret, b->ynew, b->ypnew);
}
static void driver_free(Beam *b) {
  if (b->driver) {
    if (FMU_INTEGRATOR == 0) ancf_ida_free(b->driver); else ancf_onestep_free(b->driver);
  }
  b->driver = NULL;
}

/* The tolerances of the parameters now: ancf_core.engine.accuracy.chosen_settings, for the
   integrator of the build (the Python FMU keeps it too), for the keys the scene leaves to
   solver.accuracy (rtol, atol at their start values count as left), the scene's for the
   others; tol = rtol, atol, atol_v, max_order. Adaptive Bathe takes bathe_settings', the
   others settings_for's (a one-step integrator's fixed step h: atol_v = atol / (10 h)). */
static void tolerances(Beam *b, double *tol) {
  double rtol = 0, atol = 0, acc = 0, E = 0, damping = 0, fastest, rel, chosen_rtol, chosen_atol;
  int i, unset_rtol = 0, unset_atol = 0, order;
  for (i = 0; i < FMU_NV; ++i) {
    const FmuVariable *f = &fmu_variables[i];
    if (f->role == ROLE_RTOL) rtol = b->real[i], unset_rtol = FMU_CHOSEN_RTOL && rtol == f->start;
    if (f->role == ROLE_ATOL) atol = b->real[i], unset_atol = FMU_CHOSEN_ATOL && atol == f->start;
    if (f->role == ROLE_ACCURACY) acc = b->real[i];
    if (f->role == ROLE_U && !strcmp(f->name, "E")) E = b->real[i];
    if (f->role == ROLE_U && f->slot == FMU_DAMPING_SLOT) damping = b->real[i];
  }
  tol[0] = rtol, tol[1] = atol, tol[2] = FMU_SCENE_ATOL_V, tol[3] = FMU_SCENE_ORDER;
  if (!(unset_rtol || unset_atol || FMU_CHOSEN_ORDER || FMU_CHOSEN_ATOL_V)) return;
  if (FMU_INTEGRATOR == 1 && FMU_STEP == 0.0) { /* adaptive Bathe: bathe_settings */
    double growth = pow(FMU_T_END > 1.0 ? FMU_T_END : 1.0, FMU_BATHE_DURATION_EXPONENT);
    chosen_rtol = pow(acc / (FMU_BATHE_ERROR_FACTOR * FMU_LENGTH * growth), 1.5);
    chosen_atol = FMU_LENGTH >= 1.0 ? chosen_rtol : chosen_rtol * FMU_LENGTH;
    if (unset_rtol) tol[0] = chosen_rtol;
    if (unset_atol) tol[1] = chosen_atol;
    if (FMU_CHOSEN_ATOL_V) /* atol / (10 h_B), h_B = 0.063 s rtol^(1/3): bathe_settings */
      tol[2] = unset_atol ? chosen_atol / (FMU_BATHE_VELOCITY_STEPS * (FMU_BATHE_STEP_PER_CBRT_RTOL
                                           * pow(chosen_rtol, 1.0 / 3.0)))
                          : 0.0;
    tol[3] = FMU_CHOSEN_ORDER ? 5 : FMU_SCENE_ORDER; /* IDA's, unread */
    return;
  }
  fastest = FMU_FASTEST_PER_SQRT_E * sqrt(E);
  if (damping > 0 && FMU_DAMPED_LIMIT / damping < fastest) fastest = FMU_DAMPED_LIMIT / damping;
  rel = acc / FMU_LENGTH;
  order = FMU_CHOSEN_ORDER ? (rel * fastest >= FMU_LOW_ORDER_ABOVE ? 2 : 5) : FMU_SCENE_ORDER;
  chosen_rtol = (order <= 2 ? FMU_RTOL_PER_ACCURACY_2 : FMU_RTOL_PER_ACCURACY_5) * rel;
  chosen_rtol = pow(10.0, floor(2.0 * log10(chosen_rtol) + 1e-9) / 2.0);
  chosen_atol = FMU_LENGTH >= 1.0 ? chosen_rtol
              : pow(10.0, floor(2.0 * log10(chosen_rtol * FMU_LENGTH) + 1e-9) / 2.0);
  if (unset_rtol) tol[0] = chosen_rtol;
  if (unset_atol) tol[1] = chosen_atol;
  if (FMU_CHOSEN_ATOL_V) /* a scene that sets atol holds the velocities to it (0) */
    tol[2] = !unset_atol ? 0.0
           : FMU_STEP > 0.0 ? chosen_atol / (FMU_BATHE_VELOCITY_STEPS * FMU_STEP) /* fixed step */
           : (order <= 2 ? FMU_VELOCITY_RATIO_2 : FMU_VELOCITY_RATIO_5) * chosen_atol;
  tol[3] = order;
}

/* The driver for tolerances tol (Settings.of: per-unknown atol; IDA's id); NULL with why */
static void *make_driver(const double *tol, char *why, int len) {
  double atol[FMU_N], id[FMU_N], atol_v = tol[2] > 0 ? tol[2] : tol[1];
  int i;
  for (i = 0; i < FMU_N; ++i) {
    atol[i] = fmu_kind[i] == 1 ? atol_v : fmu_kind[i] == 2 ? FMU_MULTIPLIER_ATOL
            : fmu_kind[i] == 3 ? FMU_CORRECTION_ATOL_FACTOR * tol[1] : tol[1];
    id[i] = 1.0;
  }
  for (i = 0; i < FMU_NALG; ++i) id[fmu_alg[i]] = 0.0;
  if (FMU_INTEGRATOR == 0)
    return ancf_ida_create(FMU_N, FMU_LBAND, FMU_UBAND, tol[0], atol, id, (int)tol[3],
                           FMU_MAX_STEPS, FMU_NU, FMU_EXPLICIT, why, len);
  {
    void *d = ancf_onestep_create(FMU_N, FMU_LBAND, FMU_UBAND, tol[0], atol, fmu_alg, FMU_NALG,
                                  fmu_pos, fmu_vel, FMU_NPOS, FMU_INTEGRATOR == 1 ? 0 : 1,
                                  fmu_coef, FMU_STEP, FMU_MAX_STEPS, FMU_NU, FMU_DAMPING_SLOT,
                                  FMU_T_END, why, len);
    if (d && ancf_onestep_set_z_exact(d, FMU_Z_EXACT) != 0) {
      snprintf(why, len, "ancf_onestep_set_z_exact(%d) failed", FMU_Z_EXACT);
      ancf_onestep_free(d);
      return NULL;
    }
    return d;
  }
}

/* ---- the stepper (ancf_core.engine.stepper.Stepper) ------------------------------------------ */

static int stepper_reset(Beam *b) {
  int i;
  memcpy(b->u, fmu_u0, sizeof b->u);
  for (i = 0; i < FMU_NV; ++i)
    if (fmu_variables[i].role == ROLE_U) b->u[fmu_variables[i].slot] = b->real[i];
  for (i = 0; i < FMU_NIN; ++i) b->u[fmu_input_slot[i]] = 0.0; /* inputs start at 0 */
  b->u_dirty = 1;
  b->t = 0.0;
  b->steps = 0;
  return set_coordinates(b, fmu_e0, b->zero);
}

#define DRIVER_CALL(name) (FMU_INTEGRATOR == 0 ? "ancf_ida_" name : "ancf_onestep_" name)
#define LAZY (FMU_INTEGRATOR == 1) /* Bathe steps past held communication points */
#define RESTART_CALL "ancf_consistent (the restart's KKT system)"

/* (Re)start if due, then one driver call to t_target into ynew (Stepper._solve); a negative
   flag with b->failed naming the call that failed */
static int solve(Beam *b, double t_target, int land) {
  int flag;
  if (b->fresh) {
    b->failed = RESTART_CALL;
    if (restart_here(b)) return -8;
    b->failed = DRIVER_CALL("init");
    if ((flag = driver_init(b)) < 0) return flag;
    b->fresh = 0;
    b->restarts++;
  }
  b->failed = DRIVER_CALL("solve");
  return driver_solve(b, t_target, land);
}

#if FMU_PIVOT
static void advance_pivot(Beam *b, double h) {
  double *u = b->u;
  int i;
  for (i = 0; i < 2; ++i) {
    double a = fmu_pivot[5 + i] < 0 ? 0.0 : u[fmu_pivot[5 + i]];
    double p0 = u[fmu_pivot[i]], w0 = u[fmu_pivot[2 + i]];
    u[fmu_pivot[i]] = p0 + w0 * h + 0.5 * a * h * h;
    u[fmu_pivot[2 + i]] = w0 + a * h;
  }
  u[fmu_pivot[4]] = b->t + h;
  b->u_dirty = 1;
}
#endif

/* Stepper.advance; 0, else the failed flag with the stepper at t, restarting from there */
static int advance(Beam *b, double t_target, int land) {
  int flag, continued = !b->fresh;
  if (b->u_dirty) {
    b->failed = DRIVER_CALL("set_p");
    if (driver_set_p(b) < 0) return -22;
    b->u_dirty = 0;
  }
  flag = solve(b, t_target, land);
  if (flag < 0 && continued) {
    b->retries++;
    b->failed = RESTART_CALL;
    if (restart_here(b)) return -8;
    flag = solve(b, t_target, land);
  }
  if (flag < 0) {
    /* IDA's memory is spoilt: the next step restarts at t. The step's own flag is the one
       reported; should this restart fail too, that next step reports it. */
    restart_here(b);
    return flag;
  }
  memcpy(b->y, b->ynew, sizeof b->y);
  memcpy(b->yp, b->ypnew, sizeof b->yp);
  b->past = LAZY && !land;
#if FMU_PIVOT
  advance_pivot(b, t_target - b->t);
#endif
  b->t = t_target;
  return 0;
}

/* Stepper.set_inputs from the input variables; nonzero when the consistent values fail */
static int set_inputs(Beam *b) {
  double e[FMU_NE], v[FMU_NE];
  int i, changed = 0;
  for (i = 0; i < FMU_NV; ++i)
    if (fmu_variables[i].role == ROLE_INPUT && b->u[fmu_variables[i].slot] != b->real[i])
      changed = 1;
  if (!changed) return 0;
  b->changed = 1;
  if (LAZY && b->past && !b->fresh) { /* Stepper._on_path */
    b->past = 0;
    b->failed = DRIVER_CALL("rewind");
    if (ancf_onestep_rewind(b->driver, b->t, b->ynew, b->ypnew) >= 0) {
      memcpy(b->y, b->ynew, sizeof b->y);
      memcpy(b->yp, b->ypnew, sizeof b->yp);
    } else if (restart_here(b)) {
      return 1;
    }
  }
  if (FMU_JUMP_IN_PLACE && !b->fresh) {
    for (i = 0; i < FMU_NV; ++i)
      if (fmu_variables[i].role == ROLE_INPUT) b->u[fmu_variables[i].slot] = b->real[i];
    b->failed = DRIVER_CALL("set_p");
    if (driver_set_p(b) < 0) return 1;
    b->failed = RESTART_CALL;
    memcpy(b->ynew, b->y, sizeof b->y);
    memcpy(b->ypnew, b->yp, sizeof b->yp);
    if (FMU_INTEGRATOR != 0 && ancf_onestep_consistent(b->driver, b->t, b->ynew, b->ypnew) >= 0) {
      memcpy(b->y, b->ynew, sizeof b->y);
      memcpy(b->yp, b->ypnew, sizeof b->yp);
    } else if (restart_here(b)) {
      return 1;
    }
  } else if (!b->fresh) {
    b->failed = "ancf_coordinates or ancf_consistent (the restart at the new inputs)";
    if (coordinates(b)) return 1;
    memcpy(e, b->e, sizeof e);
    memcpy(v, b->v, sizeof v);
    for (i = 0; i < FMU_NV; ++i)
      if (fmu_variables[i].role == ROLE_INPUT) b->u[fmu_variables[i].slot] = b->real[i];
    if (set_coordinates(b, e, v)) return 1;
  }
  for (i = 0; i < FMU_NV; ++i)
    if (fmu_variables[i].role == ROLE_INPUT) b->u[fmu_variables[i].slot] = b->real[i];
  b->u_dirty = 1;
  return 0;
}

/* Outputs at the current state with the inputs set now (AncfBeam._publish) */
static int publish(Beam *b) {
  if (b->inputs_changed && set_inputs(b)) return 1;
  b->inputs_changed = 0;
  return evaluate_outputs(b);
}

/* ---- parameters ------------------------------------------------------------------------------ */

static int is_parameter(int role) { return role <= ROLE_FIXED; }

static int outside(const FmuRule *r, double x) {
  return !((r->lo_open ? x > r->lo : x >= r->lo) && (r->hi_open ? x < r->hi : x <= r->hi));
}

static int known_element(const char *s) {
  int i;
  for (i = 0; fmu_element_names[i]; ++i)
    if (!strcmp(s, fmu_element_names[i])) return 1;
  return 0;
}

/* One parameter's problem into text (0: none): the schema's range (its message), else a
   structural value other than the built one (the --set that builds it). */
static int parameter_problem(const Beam *b, int i, char *text, size_t len) {
  const FmuVariable *f = &fmu_variables[i];
  char shown[TEXT_MAX + 8];
  int bad_range = 0, changed = 0;
  if (f->type == TYPE_REAL) {
    py_repr(b->real[i], shown, sizeof shown);
    bad_range = f->rule >= 0 && outside(&fmu_rules[f->rule], b->real[i]);
    changed = b->real[i] != f->start;
  } else if (f->type == TYPE_INTEGER) {
    snprintf(shown, sizeof shown, "%d", b->integer[i]);
    bad_range = f->rule >= 0 && outside(&fmu_rules[f->rule], (double)b->integer[i]);
    changed = b->integer[i] != (int)f->start;
  } else {
    snprintf(shown, sizeof shown, "'%s'", b->text[i]);
    bad_range = !known_element(b->text[i]);
    changed = strcmp(b->text[i], f->start_text) != 0;
  }
  if (bad_range)
    snprintf(text, len, "%s = %s: %s", f->key, shown, fmu_rules[f->rule].message);
  else if (f->role == ROLE_FIXED && changed)
    snprintf(text, len, "%s = %s: shapes the compiled code of this standalone FMU, built with "
             "%s = %s; build one for this value: ancf fmu build --standalone --set %s=%s",
             f->key, shown, f->key, f->start_text, f->key, shown);
  else
    return 0;
  return 1;
}

/* Every parameter's problem in the Python FMU's form: "initialisation failed (FMU
   parameter(s) E, nu): " and a line "  - key = value: reason" each (SceneError's); 0 when
   there is none. */
static int parameter_problems(Beam *b) {
  char names[1024] = "", lines[MESSAGE_MAX - 1200] = "", one[600];
  int i, n = 0;
  for (i = 0; i < FMU_NV; ++i) {
    if (!is_parameter(fmu_variables[i].role) || !parameter_problem(b, i, one, sizeof one))
      continue;
    if (n++) strncat(names, ", ", sizeof names - strlen(names) - 1);
    strncat(names, fmu_variables[i].name, sizeof names - strlen(names) - 1);
    strncat(lines, n > 1 ? "\n  - " : "  - ", sizeof lines - strlen(lines) - 1);
    strncat(lines, one, sizeof lines - strlen(lines) - 1);
  }
  if (n)
    snprintf(b->failure, sizeof b->failure, "initialisation failed (FMU parameter(s) %s): %s",
             names, lines);
  return n;
}

static int needs_build(const Beam *b) {
  int i;
  if (!b->has_stepper) return 1;
  for (i = 0; i < FMU_NV; ++i) {
    if (!is_parameter(fmu_variables[i].role)) continue;
    if (b->real[i] != b->built[i] || b->integer[i] != b->built_integer[i] ||
        strcmp(b->text[i], b->built_text[i]))
      return 1;
  }
  return 0;
}

/* Model and stepper from the parameters (AncfBeam._build): a new driver, the initial state,
   the outputs there. fmi2Error, the reason logged and kept for doStep, when they are refused. */
static fmi2Status build(Beam *b) {
  double tol[4];
  char why[512];
  b->has_stepper = 0;
  b->failure[0] = 0;
  driver_free(b);
  if (parameter_problems(b)) FAIL(b, fmi2Error, "%s", b->failure);
  tolerances(b, tol);
  b->driver = make_driver(tol, why, sizeof why);
  if (!b->driver) {
    snprintf(b->failure, sizeof b->failure, "initialisation failed: the integrator could not "
             "be created: %s", why);
    FAIL(b, fmi2Error, "%s", b->failure);
  }
  say(b, fmi2OK, "logAll", "integrator %s: rtol = %.17g, atol = %.17g, atol_v = %.17g, "
      "max_order = %d", FMU_INTEGRATOR == 0 ? "ida" : FMU_INTEGRATOR == 1 ? "bathe"
      : "generalized_alpha", tol[0], tol[1], tol[2], (int)tol[3]);
  if (stepper_reset(b)) {
    snprintf(b->failure, sizeof b->failure, "initialisation failed: ancf_consistent (the "
             "initial state's KKT system) failed");
    FAIL(b, fmi2Error, "%s", b->failure);
  }
  memcpy(b->built, b->real, sizeof b->built);
  memcpy(b->built_integer, b->integer, sizeof b->built_integer);
  memcpy(b->built_text, b->text, sizeof b->built_text);
  b->has_stepper = 1;
  b->inputs_changed = 1;
  if (publish(b)) {
    snprintf(b->failure, sizeof b->failure, "initialisation failed: ancf_outputs failed at the "
             "initial state");
    b->has_stepper = 0;
    FAIL(b, fmi2Error, "%s", b->failure);
  }
  return fmi2OK;
}

static void set_starts(Beam *b) {
  int i;
  memset(b->out, 0, sizeof b->out); /* the outputs' start values (the Python FMU's) */
  for (i = 0; i < FMU_NV; ++i) {
    const FmuVariable *f = &fmu_variables[i];
    b->real[i] = f->type == TYPE_REAL ? f->start : 0.0;
    b->integer[i] = f->type == TYPE_INTEGER ? (int)f->start : 0;
    snprintf(b->text[i], TEXT_MAX, "%s", f->type == TYPE_STRING ? f->start_text : "");
  }
}

/* ---- FMI 2.0: instances ---------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
  (void)n, (void)categories;
  if (!c) return fmi2Error;
  ((Beam *)c)->logging = on != 0;
  return fmi2OK;
}

static void release(Beam *b) {
  driver_free(b);
  free(b->arg);
  free(b->res);
  free(b->iw);
  free(b->w);
  free(b);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
  Beam *b;
  (void)resources, (void)visible;
  if (!cb || !cb->logger) return NULL; /* nowhere to say why anything fails */
  if (type != fmi2CoSimulation || !guid || strcmp(guid, FMU_GUID)) {
    cb->logger(cb->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError",
               type != fmi2CoSimulation ? "fmi2Instantiate: this FMU is co-simulation only"
                                        : "fmi2Instantiate: the GUID is not this FMU's");
    return NULL;
  }
  b = (Beam *)calloc(1, sizeof(Beam));
  if (!b) {
    cb->logger(cb->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError",
               "fmi2Instantiate: calloc of the instance gave NULL (out of memory)");
    return NULL;
  }
  b->cb = *cb;
  snprintf(b->name, sizeof b->name, "%s", name ? name : "");
  b->logging = logging != 0;
  if (!work_of(b)) {
    say(b, fmi2Error, "logStatusError", "fmi2Instantiate: calloc of the generated functions' "
        "work arrays gave NULL (out of memory)");
    release(b);
    return NULL;
  }
  set_starts(b);
  b->stage = STAGE_INSTANTIATED;
  return b;
}

void fmi2FreeInstance(fmi2Component c) {
  if (c) release((Beam *)c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean has_tol, fmi2Real tol,
                               fmi2Real start, fmi2Boolean has_stop, fmi2Real stop) {
  Beam *b = (Beam *)c;
  (void)has_tol, (void)tol, (void)has_stop, (void)stop;
  if (!b) return fmi2Error;
  if (start != 0.0) FAIL(b, fmi2Error, "fmi2SetupExperiment: startTime = %g; the beam starts "
                         "at rest at t = 0", start);
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  b->stage = STAGE_INITIALISING;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  b->stage = STAGE_STEPPING;
  return needs_build(b) ? build(b) : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  driver_free(b);
  b->has_stepper = 0;
  b->stage = STAGE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  driver_free(b);
  b->has_stepper = 0;
  b->failure[0] = 0;
  b->inputs_changed = 0;
  set_starts(b);
  b->stage = STAGE_INSTANTIATED;
  return fmi2OK;
}

/* ---- FMI 2.0: variables ---------------------------------------------------------------------- */

static const char *type_name(int type) {
  return type == TYPE_REAL ? "Real" : type == TYPE_INTEGER ? "Integer" : "String";
}
static const char *stage_name(int stage) {
  return stage == STAGE_INSTANTIATED ? "instantiated" : stage == STAGE_INITIALISING
       ? "initialising" : stage == STAGE_STEPPING ? "stepping" : "terminated";
}

/* Why a set of these variables must be refused (FMI 2.0, 4.2.4; AncfBeam._refuse), or NULL */
static const char *refusal(Beam *b, const fmi2ValueReference *vr, size_t n, int type,
                           const double *reals, const fmi2String *texts, char *why, size_t len) {
  size_t k;
  for (k = 0; k < n; ++k) {
    const FmuVariable *f;
    if (vr[k] >= FMU_NV) {
      snprintf(why, len, "no variable has value reference %u", vr[k]);
      return why;
    }
    f = &fmu_variables[vr[k]];
    if (f->type != type) {
      snprintf(why, len, "%s is of type %s, not %s", f->name, type_name(f->type),
               type_name(type));
      return why;
    }
    if (f->role == ROLE_OUTPUT) {
      snprintf(why, len, "%s is an output: it cannot be set", f->name);
      return why;
    }
    if (is_parameter(f->role) && b->stage != STAGE_INSTANTIATED &&
        b->stage != STAGE_INITIALISING) {
      snprintf(why, len, "%s is a fixed parameter: it can only be set before initialisation "
               "ends (now: %s)", f->name, stage_name(b->stage));
      return why;
    }
    if (reals && !isfinite(reals[k])) {
      char shown[32];
      py_repr(reals[k], shown, sizeof shown);
      snprintf(why, len, "%s = %s: not a finite number", f->name, shown);
      return why;
    }
    if (texts && (!texts[k] || strlen(texts[k]) >= TEXT_MAX)) {
      snprintf(why, len, "%s: a value of at most %d characters is expected", f->name,
               TEXT_MAX - 1);
      return why;
    }
  }
  return NULL;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
  Beam *b = (Beam *)c;
  char why[512];
  size_t k;
  if (!b) return fmi2Error;
  if (refusal(b, vr, n, TYPE_REAL, value, NULL, why, sizeof why))
    FAIL(b, fmi2Error, "setReal refused, nothing set: %s", why);
  for (k = 0; k < n; ++k) {
    b->real[vr[k]] = value[k];
    if (fmu_variables[vr[k]].role == ROLE_INPUT) b->inputs_changed = 1;
  }
  return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
  Beam *b = (Beam *)c;
  char why[512];
  size_t k;
  if (!b) return fmi2Error;
  if (refusal(b, vr, n, TYPE_INTEGER, NULL, NULL, why, sizeof why))
    FAIL(b, fmi2Error, "setInteger refused, nothing set: %s", why);
  for (k = 0; k < n; ++k) b->integer[vr[k]] = value[k];
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
  Beam *b = (Beam *)c;
  (void)vr, (void)value;
  if (!b) return fmi2Error;
  if (n == 0) return fmi2OK;
  FAIL(b, fmi2Error, "setBoolean refused, nothing set: this FMU has no Boolean variable");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
  Beam *b = (Beam *)c;
  char why[512];
  size_t k;
  if (!b) return fmi2Error;
  if (refusal(b, vr, n, TYPE_STRING, NULL, value, why, sizeof why))
    FAIL(b, fmi2Error, "setString refused, nothing set: %s", why);
  for (k = 0; k < n; ++k) snprintf(b->text[vr[k]], TEXT_MAX, "%s", value[k]);
  return fmi2OK;
}

static fmi2Status check_reads(Beam *b, const fmi2ValueReference *vr, size_t n, int type,
                              const char *call) {
  size_t k;
  for (k = 0; k < n; ++k) {
    if (vr[k] >= FMU_NV)
      FAIL(b, fmi2Error, "%s: no variable has value reference %u", call, vr[k]);
    if (fmu_variables[vr[k]].type != type)
      FAIL(b, fmi2Error, "%s: %s is of type %s", call, fmu_variables[vr[k]].name,
           type_name(fmu_variables[vr[k]].type));
  }
  return fmi2OK;
}

/* The outputs are initial unknowns: read in initialisation mode, the model is built with the
   parameters set so far (rebuilt at the end of initialisation if they change). */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
  Beam *b = (Beam *)c;
  fmi2Status status = fmi2OK;
  size_t k;
  int wants_outputs = 0;
  if (!b) return fmi2Error;
  if (check_reads(b, vr, n, TYPE_REAL, "fmi2GetReal") != fmi2OK) return fmi2Error;
  for (k = 0; k < n; ++k) wants_outputs |= fmu_variables[vr[k]].role == ROLE_OUTPUT;
  if (wants_outputs) {
    if (b->stage == STAGE_INITIALISING && needs_build(b)) status = build(b);
    if (b->has_stepper && b->inputs_changed && publish(b))
      FAIL(b, fmi2Error, "fmi2GetReal: the outputs with the new inputs could not be computed "
           "(ancf_consistent or ancf_outputs failed)");
  }
  for (k = 0; k < n; ++k) {
    const FmuVariable *f = &fmu_variables[vr[k]];
    /* the outputs stay readable after fmi2Terminate, as the Python FMU's */
    value[k] = f->role == ROLE_OUTPUT ? b->out[f->slot] : b->real[vr[k]];
  }
  return status;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
  Beam *b = (Beam *)c;
  size_t k;
  if (!b) return fmi2Error;
  if (check_reads(b, vr, n, TYPE_INTEGER, "fmi2GetInteger") != fmi2OK) return fmi2Error;
  for (k = 0; k < n; ++k) value[k] = b->integer[vr[k]];
  return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
  Beam *b = (Beam *)c;
  (void)vr, (void)value;
  if (!b) return fmi2Error;
  if (n == 0) return fmi2OK;
  FAIL(b, fmi2Error, "fmi2GetBoolean: this FMU has no Boolean variable");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
  Beam *b = (Beam *)c;
  size_t k;
  if (!b) return fmi2Error;
  if (check_reads(b, vr, n, TYPE_STRING, "fmi2GetString") != fmi2OK) return fmi2Error;
  for (k = 0; k < n; ++k) value[k] = b->text[vr[k]];
  return fmi2OK;
}

/* ---- FMI 2.0: stepping ----------------------------------------------------------------------- */

static const char *step_refusal(Beam *b, double t, double h, char *why, size_t len) {
  if (b->stage == STAGE_TERMINATED)
    return "the FMU was terminated (fmi2Terminate); reset or free it";
  if (b->stage != STAGE_STEPPING)
    return "initialisation has not ended (fmi2ExitInitializationMode)";
  if (b->failure[0]) return b->failure;
  if (!b->has_stepper) return "the model was not built";
  if (!(h > 0)) {
    snprintf(why, len, "communicationStepSize = %.17g must be > 0", h);
    return why;
  }
  if (fabs(t - b->t) > 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) {
    snprintf(why, len, "currentCommunicationPoint = %.17g but the FMU is at t = %.17g", t, b->t);
    return why;
  }
  return NULL;
}

/* One communication step (AncfBeam.do_step): refusals are fmi2Error; an integration failure
   is fmi2Discard, the FMU stays at the last communication point. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
  Beam *b = (Beam *)c;
  char why[512];
  const char *refused;
  long restarts;
  int flag;
  (void)no_prior;
  if (!b) return fmi2Error;
  if ((refused = step_refusal(b, t, h, why, sizeof why)) != NULL)
    FAIL(b, fmi2Error, "doStep refused: %s", refused);
  restarts = b->restarts;
  if (b->inputs_changed && set_inputs(b))
    FAIL(b, fmi2Discard, "doStep from t = %.17g by %.17g s failed: the values consistent with "
         "the new inputs could not be computed (%s)", t, h, b->failed);
  flag = advance(b, b->t + h, FMU_NIN > 0 && (b->changed || !LAZY));
  if (flag < 0)
    FAIL(b, fmi2Discard, "doStep from t = %.17g by %.17g s failed: step from t = %.9g s by h "
         "= %g s failed: %s (flag %d of %s)", t, h, b->t, h, flag_text(flag), flag, b->failed);
  b->steps++;
  b->inputs_changed = 0;
  b->changed = 0;
  if (evaluate_outputs(b))
    FAIL(b, fmi2Error, "doStep: ancf_coordinates or ancf_outputs failed at t = %.17g", b->t);
  if (b->restarts != restarts)
    say(b, fmi2OK, "logRestarts", "integrator (re)started at t = %.17g", t);
  return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  FAIL(b, fmi2Error, "fmi2CancelStep: doStep always completes before it returns");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  if (s != fmi2DoStepStatus) FAIL(b, fmi2Discard, "fmi2GetStatus: only fmi2DoStepStatus");
  *value = fmi2OK;
  return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  if (s != fmi2LastSuccessfulTime)
    FAIL(b, fmi2Discard, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
  *value = b->t;
  return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
  (void)s, (void)value;
  return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
  (void)s;
  if (!c) return fmi2Error;
  if (s == fmi2Terminated) {
    *value = fmi2False;
    return fmi2OK;
  }
  return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
  (void)s, (void)value;
  return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
  Beam *b = (Beam *)c;
  (void)vr, (void)n, (void)order, (void)value;
  if (!b) return fmi2Error;
  FAIL(b, fmi2Error, "fmi2SetRealInputDerivatives: the inputs are held over a step "
       "(canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[]) {
  Beam *b = (Beam *)c;
  (void)vr, (void)n, (void)order, (void)value;
  if (!b) return fmi2Error;
  FAIL(b, fmi2Error, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
  Beam *b = (Beam *)c;
  (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
  if (!b) return fmi2Error;
  FAIL(b, fmi2Error, "fmi2GetDirectionalDerivative: not provided");
}

/* ---- FMI 2.0: state -------------------------------------------------------------------------- */

/* The state now (AncfBeam._get_fmu_state, Stepper.get_state): a restart point, here too. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *out) {
  Beam *b = (Beam *)c;
  State *s;
  if (!b || !out) return fmi2Error;
  s = *out ? (State *)*out : (State *)calloc(1, sizeof(State));
  if (!s) FAIL(b, fmi2Error, "fmi2GetFMUstate: calloc of the state gave NULL (out of memory)");
  memcpy(s->magic, STATE_MAGIC, sizeof STATE_MAGIC);
  snprintf(s->guid, sizeof s->guid, "%s", FMU_GUID);
  memcpy(s->real, b->real, sizeof s->real);
  memcpy(s->integer, b->integer, sizeof s->integer);
  memcpy(s->text, b->text, sizeof s->text);
  s->stage = b->stage;
  s->has_stepper = b->has_stepper;
  s->inputs_changed = b->inputs_changed;
  if (b->has_stepper) {
    if (coordinates(b)) {
      if (!*out) free(s);
      FAIL(b, fmi2Error, "fmi2GetFMUstate: ancf_coordinates failed");
    }
    memcpy(s->e, b->e, sizeof s->e);
    memcpy(s->v, b->v, sizeof s->v);
    memcpy(s->u, b->u, sizeof s->u);
    s->t = b->t;
    s->steps = b->steps;
    s->h = FMU_INTEGRATOR != 0 ? ancf_onestep_get_h(b->driver) : 0.0;
    if (set_coordinates(b, s->e, s->v)) {
      if (!*out) free(s);
      FAIL(b, fmi2Error, "fmi2GetFMUstate: ancf_consistent failed at the captured state");
    }
  }
  *out = s;
  return fmi2OK;
}

/* Restore a state; the model is rebuilt first when its parameters differ from those this
   instance was built with (a state of another instance, with another E). */
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
  Beam *b = (Beam *)c;
  const State *s = (const State *)state;
  if (!b) return fmi2Error;
  if (!s || memcmp(s->magic, STATE_MAGIC, sizeof STATE_MAGIC) || strcmp(s->guid, FMU_GUID))
    FAIL(b, fmi2Error, "setFMUstate failed: not a state of this FMU");
  memcpy(b->real, s->real, sizeof b->real);
  memcpy(b->integer, s->integer, sizeof b->integer);
  memcpy(b->text, s->text, sizeof b->text);
  if (s->has_stepper) {
    if (needs_build(b) && build(b) != fmi2OK)
      FAIL(b, fmi2Error, "setFMUstate failed: %s", b->failure);
    memcpy(b->real, s->real, sizeof b->real); /* build published the initial outputs */
    b->t = s->t;
    memcpy(b->u, s->u, sizeof b->u);
    b->steps = s->steps;
    b->u_dirty = 1;
    if (FMU_INTEGRATOR != 0 && ancf_onestep_set_h(b->driver, s->h) < 0)
      FAIL(b, fmi2Error, "setFMUstate failed: ancf_onestep_set_h refused the state's step %g s",
           s->h);
    if (set_coordinates(b, s->e, s->v) || evaluate_outputs(b))
      FAIL(b, fmi2Error, "setFMUstate failed: ancf_consistent or ancf_outputs failed");
  }
  b->stage = s->stage;
  b->inputs_changed = 1;
  return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
  if (!c) return fmi2Error;
  if (state) {
    free(*state);
    *state = NULL;
  }
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
  (void)state;
  if (!c || !size) return fmi2Error;
  *size = sizeof(State);
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte out[],
                                 size_t size) {
  Beam *b = (Beam *)c;
  if (!b) return fmi2Error;
  if (!state || size < sizeof(State))
    FAIL(b, fmi2Error, "fmi2SerializeFMUstate: %zu bytes given, the state has %zu", size,
         sizeof(State));
  memcpy(out, state, sizeof(State));
  return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size,
                                   fmi2FMUstate *state) {
  Beam *b = (Beam *)c;
  State *s;
  if (!b || !state) return fmi2Error;
  if (size != sizeof(State) || memcmp(in, STATE_MAGIC, sizeof STATE_MAGIC))
    FAIL(b, fmi2Error, "fmi2DeSerializeFMUstate: %zu bytes that are not a state of this FMU "
         "(%zu bytes)", size, sizeof(State));
  if (strncmp((const char *)in + offsetof(State, guid), FMU_GUID, sizeof s->guid))
    FAIL(b, fmi2Error, "fmi2DeSerializeFMUstate: a state of another FMU (GUID %.40s)",
         (const char *)in + offsetof(State, guid));
  s = *state ? (State *)*state : (State *)malloc(sizeof(State));
  if (!s) FAIL(b, fmi2Error, "fmi2DeSerializeFMUstate: malloc gave NULL (out of memory)");
  memcpy(s, in, sizeof(State));
  *state = s;
  return fmi2OK;
}
