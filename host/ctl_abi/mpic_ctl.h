/* C ABI of the firmware controller for host tools (probe, accuracy, the firmware engine of
 * `./tools/mpic sim`): a thin adapter over mpic::control::Controller (firmware/include/mpic/
 * control/). Host only: the adapter converts doubles to and from the controller's scalar
 * (Fixed Q formats, float or double) and owns one controller instance per handle (allocated
 * at create; nothing is allocated by configure, evaluate or step).
 *
 * Units: SI throughout, as in the field names. Arrays are sized for the compile-time maxima;
 * only the configured entries are read or written. Task axes of a point: cartesian l = 3
 * (x [m], y [m], phi [rad]), cartesian l = 2 (x, y), polar l = 2 (phi [rad], r [m]) about
 * center_m; forces on a point use the same axes ([N], [N], [N m]; polar: [N m], [N]).
 */
#ifndef MPIC_CTL_H
#define MPIC_CTL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MPIC_CTL_MAX_JOINTS 6
#define MPIC_CTL_MAX_VIRTUAL 2
#define MPIC_CTL_POSE_DIM 3
#define MPIC_CTL_MAX_TASK (MPIC_CTL_POSE_DIM * (MPIC_CTL_MAX_VIRTUAL + 1))

/* Scalar of the controller build behind a handle. */
enum { MPIC_CTL_FIXED = 0, MPIC_CTL_FLOAT = 1, MPIC_CTL_DOUBLE = 2 };
/* Control law: (41)+(51); first approach (17)-(38); second approach (41), (45)-(48), (52). */
enum { MPIC_CTL_CONVENTIONAL = 0, MPIC_CTL_FIRST = 1, MPIC_CTL_SECOND = 2 };
/* Task coordinates of a point. */
enum { MPIC_CTL_CARTESIAN = 0, MPIC_CTL_POLAR = 1 };
/* Desired trajectory of a point: hold hold_X; the quintic polar trajectory (55). */
enum { MPIC_CTL_HOLD = 0, MPIC_CTL_POLAR_QUINTIC = 1 };

typedef struct {
  int32_t link;       /* k, 1..num_joints */
  double s_m;         /* distance from joint k along link k [m], 0..length */
  int32_t dim;        /* l: 2 or 3 (polar: 2) */
  int32_t coords;     /* MPIC_CTL_CARTESIAN or MPIC_CTL_POLAR */
  double center_m[2]; /* polar origin, world frame [m] */
  /* Target impedance (6)/(7), row-major, the top-left dim x dim block is used: inertia
   * [kg | kg m^2], viscosity [N s/m | N m s/rad], stiffness [N/m | N m/rad]. An axis whose row
   * and column are zero in all three is free. */
  double M[3][3];
  double B[3][3];
  double K[3][3];
  int32_t trajectory;          /* MPIC_CTL_HOLD or MPIC_CTL_POLAR_QUINTIC */
  double hold_X[3];            /* hold: desired task coordinates (dim used) */
  double quintic_r_m;          /* (55): desired radius [m] */
  double quintic_tf_s;         /* (55): duration of the turn [s], > 0 */
  double quintic_phi0_rad;     /* (55): start angle [rad] */
} mpic_ctl_point;

typedef struct {
  int32_t num_joints; /* N, 2..6 (must equal the build's compile-time N for the handle) */
  double length_m[MPIC_CTL_MAX_JOINTS];
  double com_m[MPIC_CTL_MAX_JOINTS];        /* centre of mass from joint k [m] */
  double mass_kg[MPIC_CTL_MAX_JOINTS];
  double inertia_kgm2[MPIC_CTL_MAX_JOINTS]; /* about the centre of mass */
  double friction_Nms[MPIC_CTL_MAX_JOINTS]; /* viscous joint friction of the model */
  double gravity_mps2;                      /* along world -y, 0 in a horizontal plane */
  int32_t law;                              /* MPIC_CTL_CONVENTIONAL / FIRST / SECOND */
  double rate_hz;                           /* control rate, dt = 1 / rate_hz */
  double d_Nms;                             /* d of (51), (52) [N m s/rad], >= 0 */
  int32_t num_virtual;                      /* virtual end-points, 0..2 */
  mpic_ctl_point end_effector;
  mpic_ctl_point virtual_points[MPIC_CTL_MAX_VIRTUAL];
  /* Diagonal of the weight W of (22) (first approach), in J_c row order [v1; v2; e], the
   * configured dims only; all zero = identity. */
  double W_diag[MPIC_CTL_MAX_TASK];
  double tau_max_Nm[MPIC_CTL_MAX_JOINTS];        /* |tau_k| limit, 0 = none */
  double slew_max_Nm_per_s[MPIC_CTL_MAX_JOINTS]; /* |dtau_k/dt| limit, 0 = none */
} mpic_ctl_config;

typedef struct {
  double t_s;                                   /* trajectory time [s] */
  double q_rad[MPIC_CTL_MAX_JOINTS];
  double qd_radps[MPIC_CTL_MAX_JOINTS];
  double f_e[MPIC_CTL_POSE_DIM];                /* measured end-effector force (dim used) */
  double f_v[MPIC_CTL_MAX_VIRTUAL][MPIC_CTL_POSE_DIM]; /* measured virtual end-point forces */
} mpic_ctl_sample;

typedef struct {
  double tau_Nm[MPIC_CTL_MAX_JOINTS];
  uint32_t status;                       /* MPIC_CTL_STATUS_* bits */
  int32_t level_rank[2];                 /* rank found per priority level (diagnostic) */
} mpic_ctl_command;

/* Status bits of a command (the same values as mpic::control::StatusBit). */
#define MPIC_CTL_STATUS_SATURATED 0x1u      /* a fixed-point value saturated in this step */
#define MPIC_CTL_STATUS_TORQUE_LIMIT 0x2u   /* a joint torque limit clipped the command */
#define MPIC_CTL_STATUS_SLEW_LIMIT 0x4u     /* a slew-rate limit clipped the command */
#define MPIC_CTL_STATUS_NEAR_SINGULAR 0x8u  /* end-effector level rank-deficient or M pivot floor */
#define MPIC_CTL_STATUS_CONFIG_REJECTED 0x10u /* the last configure() was rejected */
#define MPIC_CTL_STATUS_NOT_CONFIGURED 0x20u  /* no valid configuration: zero torque */
#define MPIC_CTL_STATUS_BAD_SAMPLE 0x40u      /* NaN/Inf or out-of-range input: zero torque */

/* Error codes of mpic_ctl_configure (the same values as mpic::control::ConfigError). */
enum {
  MPIC_CTL_OK = 0,
  MPIC_CTL_E_SIZE = 1,            /* num_joints / num_virtual differ from the build's sizes */
  MPIC_CTL_E_NOT_FINITE = 2,      /* a NaN or Inf anywhere in the configuration */
  MPIC_CTL_E_NEGATIVE = 3,        /* a length, mass, inertia, friction, d, limit ... < 0 */
  MPIC_CTL_E_POINT = 4,           /* link outside 1..N, or s_m outside 0..length (beyond its link) */
  MPIC_CTL_E_TASK = 5,            /* dim / coords / trajectory combination not supported */
  MPIC_CTL_E_NOT_SYMMETRIC = 6,   /* a target matrix is not symmetric */
  MPIC_CTL_E_NOT_POSITIVE = 7,    /* a target matrix is not PSD, or not PD where the law needs it */
  MPIC_CTL_E_RANGE = 8,           /* a parameter does not fit its Q format (fixed-point build) */
  MPIC_CTL_E_LAW = 9,             /* unknown law */
  MPIC_CTL_E_RATE = 10,           /* rate_hz <= 0 */
  MPIC_CTL_E_WEIGHT = 11,         /* W_diag has a zero among non-zero entries */
  MPIC_CTL_E_MODEL = 12,          /* a link length or mass <= 0, or the centre of mass off the link */
  MPIC_CTL_E_ENVELOPE = 13        /* outside the declared envelope: mpic_ctl_config_detail says where */
};

typedef struct mpic_ctl mpic_ctl;

/* A controller for scalar MPIC_CTL_FIXED/FLOAT/DOUBLE, num_joints joints and num_virtual
 * virtual end-points (the compile-time sizes); NULL for unsupported values. */
mpic_ctl* mpic_ctl_create(int32_t scalar, int32_t num_joints, int32_t num_virtual);
void mpic_ctl_destroy(mpic_ctl* ctl);
/* Validate and apply a configuration: 0 on success, else an error code (mpic_ctl_error_name);
 * on error the previous configuration stays in force. */
int32_t mpic_ctl_configure(mpic_ctl* ctl, const mpic_ctl_config* config);
/* One control step with its memory (slew-rate limit) carried to the next. Returns status. */
uint32_t mpic_ctl_step(mpic_ctl* ctl, const mpic_ctl_sample* sample, mpic_ctl_command* command);
/* The same computation with no memory (no slew-rate state): a pure function of the sample. */
uint32_t mpic_ctl_evaluate(mpic_ctl* ctl, const mpic_ctl_sample* sample, mpic_ctl_command* command);
/* Evaluate `count` samples (probe / accuracy in one call); returns the OR of the statuses. */
uint32_t mpic_ctl_evaluate_many(mpic_ctl* ctl, const mpic_ctl_sample* samples,
                                mpic_ctl_command* commands, int32_t count);
/* Forget the slew-rate memory. */
void mpic_ctl_reset(mpic_ctl* ctl);
/* Where a fixed-point step saturates: evaluates the sample as mpic_ctl_evaluate does (the same
 * command) and returns the first stage of the step after which a value had saturated (the
 * stage whose result carries the first SATURATED cause: mpic_ctl_stage_name), 0 if none did
 * (or the sample was not evaluated), -1 for the floating-point builds (no per-value flag). */
int32_t mpic_ctl_first_saturated_stage(mpic_ctl* ctl, const mpic_ctl_sample* sample,
                                       mpic_ctl_command* command);
/* Name of a stage code of mpic_ctl_first_saturated_stage ("task_mobility", "law", ...; 0
 * "none"); never NULL. */
const char* mpic_ctl_stage_name(int32_t stage);
/* Name of an error code of configure ("ok", "not_symmetric", ...); never NULL. */
const char* mpic_ctl_error_name(int32_t code);
/* Why the last configure was rejected with MPIC_CTL_E_ENVELOPE, in words (the parameter, where,
 * its value and the limit), NUL-terminated into buf of size bytes (truncated); "" otherwise.
 * Returns the length of the whole text. */
int32_t mpic_ctl_config_detail(const mpic_ctl* ctl, char* buf, int32_t size);

#ifdef __cplusplus
}
#endif

#endif /* MPIC_CTL_H */
