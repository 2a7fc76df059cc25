/* The C ABI of the rbc kernels (src/lammps/), called by the style classes of this plugin.
 * Each struct mirrors a #[repr(C)] struct of the Rust side field by field; tests/abi_layout.rs compiles
 * this header and fails on any difference in size, alignment or field offset. */

#ifndef RBC_KERNELS_H
#define RBC_KERNELS_H

#include <cstddef>
#include <cstdint>

extern "C" {

/* src/lammps/abi.rs: how a compute reports a failure (message naming atom ids and the step). */
struct RbcReport {
  const int *tag;    /* atom->tag of owned and ghost atoms */
  int nall;
  int64_t step;      /* update->ntimestep */
  char *message;     /* filled on failure, NUL-terminated */
  size_t capacity;
};

enum { RBC_OK = 0, RBC_ERROR = 1 };

/* src/lammps/bond_wlcpow.rs: bond_style rbc/wlcpow. */
struct RbcWlcPowCoeff {
  double kbt, p, x0, n; /* bond_coeff order; n = 0 for `none` (no POW term) */
};

struct RbcBondWlcPowArgs {
  const double (*x)[3];    /* nall rows */
  const double (*xref)[3]; /* nall rows: per-atom custom array rbc_xref */
  double (*f)[3];          /* nall rows, accumulated into */
  int nlocal, nall, newton_bond;
  const int (*bondlist)[3]; /* nbondlist rows of {i1, i2, type} */
  int nbondlist;
  const RbcWlcPowCoeff *coeff; /* ntypes + 1 entries, [0] unused */
  int ntypes;
  double *ebond, *fbond;   /* nbondlist each for ev_tally, or both null */
};

int rbc_bond_wlcpow_compute(const RbcBondWlcPowArgs *args, const RbcReport *report);
int rbc_bond_wlcpow_single(const RbcWlcPowCoeff *coeff, const double (*xref_i)[3],
                           const double (*xref_j)[3], double rsq, int i, int j, double *energy,
                           double *fforce, const RbcReport *report);
int rbc_bond_wlcpow_check_coeff(const RbcWlcPowCoeff *coeff, char *message, size_t capacity);
}

static_assert(sizeof(RbcWlcPowCoeff) == 4 * sizeof(double), "RbcWlcPowCoeff layout");

/* src/lammps/pair_dpd.rs: pair_style rbc/dpd. */
extern "C" {
struct RbcDpdCoeff {
  double a, gamma, rc, s; /* pair_coeff order */
};

struct RbcPairTally {
  int i, j;      /* local indices of an interacting pair */
  double energy; /* conservative energy */
  double fpair;  /* force on i over x_i - x_j */
};

struct RbcPairDpdArgs {
  const double (*x)[3], (*v)[3]; /* nall rows */
  double (*f)[3];                /* nall rows, accumulated into */
  const int *type, *tag;         /* nall each */
  int nlocal, nall, newton_pair;
  int inum;                      /* the half neighbour list, as NeighList holds it */
  const int *ilist, *numneigh;
  const int *const *firstneigh;
  double special_lj[4];
  int neighmask, sbbits;         /* NEIGHMASK, SBBITS */
  const RbcDpdCoeff *coeff;      /* (ntypes + 1)^2, symmetric */
  int ntypes;
  double kbt, dt;                /* force->boltz * T, update->dt */
  uint32_t seed;
  int64_t step;                  /* update->ntimestep */
  RbcPairTally *tally;           /* tally_capacity entries, or null */
  int tally_capacity;
  int *ntally;                   /* receives the number of interacting pairs */
};

int rbc_pair_dpd_compute(const RbcPairDpdArgs *args, const RbcReport *report);
int rbc_pair_dpd_single(const RbcDpdCoeff *coeff, double rsq, double factor_lj, double *energy,
                        double *fforce, char *message, size_t capacity);
int rbc_pair_dpd_check_coeff(double kbt, const RbcDpdCoeff *coeff, char *message, size_t capacity);
}

static_assert(sizeof(RbcDpdCoeff) == 4 * sizeof(double), "RbcDpdCoeff layout");
static_assert(sizeof(RbcPairTally) == 24, "RbcPairTally layout");

/* src/lammps/fix_coupling.rs: fix rbc/coupling. */
extern "C" {
struct RbcCouplingSite; /* opaque Rust state */

struct RbcCouplingParams {
  double kbs, sigma_bs;
  int breakable, one_third, thermostat;
  double kbt, cbs, fbs;
  uint32_t seed;
};

struct RbcCouplingAtoms {
  const double (*x)[3], (*v)[3]; /* nall rows */
  const int *tag, *mask;         /* nall, nlocal */
  int groupbit, nlocal, nall;
  const int *partner;            /* i_rbc_partner, nlocal */
  int *centre, *broken;          /* i_rbc_centre, i_rbc_broken, nlocal; written back */
  double half_box;               /* half the shortest periodic box edge, or infinity */
};

struct RbcCouplingOut {
  double energy, virial[6]; /* this rank's elastic energy; virial of all coupling forces */
};

RbcCouplingSite *rbc_coupling_create(const int (*tri)[3], int ntri, char *message, size_t capacity);
void rbc_coupling_destroy(RbcCouplingSite *site);
int rbc_coupling_check_params(const RbcCouplingParams *params, char *message, size_t capacity);
int rbc_coupling_rebuild(RbcCouplingSite *site, const RbcCouplingAtoms *atoms, const RbcReport *report);
/* eatom, vatom: nall rows each, or null; a quarter of each connection's elastic energy and virial
   to each of its four atoms (owned or ghost). */
int rbc_coupling_compute(RbcCouplingSite *site, const RbcCouplingAtoms *atoms,
                         const RbcCouplingParams *params, int thermostat, double dt, double (*f)[3],
                         double *eatom, double (*vatom)[6], RbcCouplingOut *out,
                         const RbcReport *report);
}

/* ---- Membrane styles (src/lammps/{dihedral_bending,angle_area,fix_volume,bond_visc}.rs) ---- */

extern "C" {

/* dihedral_style rbc/bending. */
struct RbcBendingCoeff {
  double kb, theta0; /* dihedral_coeff order; theta0 in degrees */
};

struct RbcDihedralBendingArgs {
  const double (*x)[3];
  double (*f)[3];
  int nlocal, nall, newton_bond;
  const int (*dihedrallist)[5]; /* ndihedrallist rows of {i1, i2, i3, i4, type} */
  int ndihedrallist;
  const RbcBendingCoeff *coeff; /* ntypes + 1 entries, [0] unused */
  int ntypes;
  double fold_limit;          /* degrees */
  double *edihedral;          /* ndihedrallist, or null */
  double (*fdihedral)[9];     /* forces on i1, i3, i4 per dihedral, or null */
};

int rbc_dihedral_bending_compute(const RbcDihedralBendingArgs *args, const RbcReport *report);
int rbc_dihedral_bending_check_coeff(const RbcBendingCoeff *coeff, double fold_limit, char *message,
                                     size_t capacity);
int rbc_dihedral_bending_check_fold_limit(double fold_limit, char *message, size_t capacity);

/* angle_style rbc/area. */
struct RbcAreaCoeff {
  double kl, c;       /* angle_coeff N kl C */
  double prestress;   /* 1: angle_coeff N kl prestress f T (c = 0), 0: the form above */
  double f, tension;  /* prestress form: springs' rest tension, prestress T */
};

struct RbcAngleAreaArgs {
  const double (*x)[3];
  const double (*xref)[3];
  double (*f)[3];
  int nlocal, nall, newton_bond;
  const int (*anglelist)[4]; /* nanglelist rows of {i1, i2, i3, type} */
  int nanglelist;
  const RbcAreaCoeff *coeff; /* ntypes + 1 entries, [0] unused */
  int ntypes;
  double *eangle;           /* nanglelist, or null */
  double (*fangle)[6];      /* forces on i1, i3 per angle, or null */
};

int rbc_angle_area_compute(const RbcAngleAreaArgs *args, const RbcReport *report);
int rbc_angle_area_single(const RbcAreaCoeff *coeff, const double (*x)[3], const double (*xref)[3],
                          const int *atoms, double *energy, const RbcReport *report);
int rbc_angle_area_check_coeff(const RbcAreaCoeff *coeff, char *message, size_t capacity);

/* fix rbc/volume. */
struct RbcVolumeCoeff {
  double ka, kv, vratio; /* vratio: target volume / V0 */
};

struct RbcFixVolumeArgs {
  const double (*x)[3];     /* nall rows: atom->x or rbc_xref */
  const double (*shift)[3]; /* nlocal rows: unwrapping lattice vector per owned atom, or null */
  double (*f)[3];           /* nall rows */
  const int *molecule, *mask;
  int groupbit;
  int nlocal, nall, newton_bond;
  const int (*anglelist)[4];
  int nanglelist;
  int angle_type;
  const int *cell_of_molecule; /* nmolecule entries, -1 for no cell */
  int nmolecule;
  int ncells;
};

int rbc_fix_volume_mark_cells(const RbcFixVolumeArgs *args, int *marks, const RbcReport *report);
int rbc_fix_volume_sums(const RbcFixVolumeArgs *args, double *sums, const RbcReport *report);
int rbc_fix_volume_cells(const RbcVolumeCoeff *coeff, int ncells, const double *totals,
                         const double *reference, const int *molecule_of_cell, double *energy,
                         double *slope, char *message, size_t capacity);
int rbc_fix_volume_forces(const RbcFixVolumeArgs *args, const double *totals, const double *energy,
                          const double *slope, double *eatom, double (*vatom)[6], double *virial,
                          const RbcReport *report);
int rbc_fix_volume_check_coeff(const RbcVolumeCoeff *coeff, char *message, size_t capacity);

/* bond_style rbc/visc. */
struct RbcViscCoeff {
  double gamma_t, gamma_c, kbt; /* bond_coeff order */
};

struct RbcBondViscArgs {
  const double (*x)[3];
  const double (*v)[3];
  const int *tag;
  double (*f)[3];
  int nlocal, nall, newton_bond;
  const int (*bondlist)[3];
  int nbondlist;
  const RbcViscCoeff *coeff; /* ntypes + 1 entries, [0] unused */
  int ntypes;
  uint32_t seed;
  int64_t step;
  double dt;
  double (*fbond)[3]; /* force on i1 per bond, or null */
};

int rbc_bond_visc_compute(const RbcBondViscArgs *args, const RbcReport *report);
int rbc_bond_visc_check_coeff(const RbcViscCoeff *coeff, char *message, size_t capacity);
}

static_assert(sizeof(RbcBendingCoeff) == 2 * sizeof(double), "RbcBendingCoeff layout");
static_assert(sizeof(RbcAreaCoeff) == 5 * sizeof(double), "RbcAreaCoeff layout");
static_assert(sizeof(RbcViscCoeff) == 3 * sizeof(double), "RbcViscCoeff layout");
/* The same sizes are asserted on the Rust side; a field added on one side only trips one of them. */
static_assert(sizeof(RbcDihedralBendingArgs) == 88, "RbcDihedralBendingArgs layout");
static_assert(sizeof(RbcAngleAreaArgs) == 88, "RbcAngleAreaArgs layout");
static_assert(sizeof(RbcFixVolumeArgs) == 88, "RbcFixVolumeArgs layout");
static_assert(sizeof(RbcBondViscArgs) == 104, "RbcBondViscArgs layout");

/* ---- fix rbc/pipette (src/lammps/fix_pipette.rs) ---- */
extern "C" {
struct RbcPipetteCoeff {
  double mouth[3], axis[3];
  double radius, rim, k, delta, dp;
};

struct RbcFixPipetteArgs {
  const double (*x)[3];     /* nall rows */
  const double (*shift)[3]; /* nlocal rows: unwrapping lattice vector of each owned atom */
  double (*f)[3];           /* nall rows, accumulated into */
  const int *mask;
  int groupbit, nlocal, nall, newton_bond;
  const int (*anglelist)[4];
  int nanglelist, angle_type;
  double *eatom;            /* nall, or null: each atom's contact energy, accumulated into */
  double (*vatom)[6];       /* nall rows, or null: (x - mouth) x f of the fix's forces on it */
};

/* Written by rbc_fix_pipette_forces: energy, virial[6], suction force[3], contact force[3]. */
enum { RBC_PIPETTE_TOTALS = 13 };

int rbc_fix_pipette_check_coeff(const RbcPipetteCoeff *coeff, char *message, size_t capacity);
int rbc_fix_pipette_length(const RbcPipetteCoeff *coeff, const RbcFixPipetteArgs *args, double *length,
                           const RbcReport *report);
int rbc_fix_pipette_forces(const RbcPipetteCoeff *coeff, const RbcFixPipetteArgs *args, double length,
                           double *out, const RbcReport *report);
}
static_assert(sizeof(RbcPipetteCoeff) == 88, "RbcPipetteCoeff layout");
static_assert(sizeof(RbcFixPipetteArgs) == 80, "RbcFixPipetteArgs layout");
/* ---- Bounce-back boundaries (src/lammps/{fix_wall,fix_bounce}.rs) ---- */

extern "C" {

/* fix rbc/wall. */
struct RbcWallParams {
  int axis;                 /* 0, 1, 2 for x, y, z */
  double lo, lo_velocity[3];
  double hi, hi_velocity[3];
  double boxlo[3], boxhi[3]; /* domain->boxlo, boxhi */
  int periodic[3];           /* domain->periodicity */
};

int rbc_wall_check(const RbcWallParams *params, char *message, size_t capacity);
int rbc_wall_apply(const RbcWallParams *params, double (*x)[3], double (*v)[3], const int *mask,
                   int groupbit, int nlocal, double dt, int64_t *bounces, const RbcReport *report);

/* fix rbc/bounce. */
struct RbcBounceSite; /* opaque Rust state */

struct RbcBounceAtoms {
  double (*x)[3], (*v)[3];         /* nall rows */
  const int *tag, *type, *mask;    /* nall each */
  int groupbit, nlocal;
  int inner_type, outer_type;
  double boxlo[3], boxhi[3];
  int periodic[3];
  int nall;
};

/* What the ghost cutoff must cover this step (src/lammps/fix_bounce.rs, Reach): edge +
   fluid_since_build + vertex_since_build, each the largest along one axis. */
struct RbcBounceReach {
  double edge, fluid_since_build, vertex_since_build, fluid_step, vertex_step;
};

RbcBounceSite *rbc_bounce_create(const int (*tri)[3], int ntri, char *message, size_t capacity);
void rbc_bounce_destroy(RbcBounceSite *site);
int rbc_bounce_classify(const RbcBounceSite *site, const RbcBounceAtoms *atoms, int *vertex,
                        const RbcReport *report);
int rbc_bounce_triangles_from(const RbcBounceSite *site, int tag, const int (**rows)[4]);
int rbc_bounce_rebuild(RbcBounceSite *site, const RbcBounceAtoms *atoms, const int (*found)[4],
                       int n, double cutoff, const RbcReport *report);
int rbc_bounce_record(RbcBounceSite *site, const RbcBounceAtoms *atoms, const double *inverse_mass,
                      const RbcReport *report);
int rbc_bounce_apply(RbcBounceSite *site, const RbcBounceAtoms *atoms, const double *inverse_mass,
                     double dt, double (*reactions)[3], int64_t *reflections,
                     RbcBounceReach *reach, const RbcReport *report);
int rbc_bounce_whole(RbcBounceSite *site, int check, const int *tags, const double (*rows)[3],
                     int n, const RbcReport *report);
int rbc_bounce_leaks(const RbcBounceSite *site, const RbcBounceAtoms *atoms, int *ids, int capacity,
                     int64_t *count, const RbcReport *report);
}

static_assert(sizeof(RbcWallParams) == 136, "RbcWallParams layout");
static_assert(sizeof(RbcBounceAtoms) == 120, "RbcBounceAtoms layout");
static_assert(sizeof(RbcBounceReach) == 40, "RbcBounceReach layout");

#endif
