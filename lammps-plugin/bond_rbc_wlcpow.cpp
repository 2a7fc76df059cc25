/* bond_style rbc/wlcpow (see bond_rbc_wlcpow.h). */

#include "bond_rbc_wlcpow.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neighbor.h"
#include "update.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;

namespace {
// The per-atom custom array with each atom's reference (stress-free) position:
// fix ID all property/atom d2_rbc_xref 3 ghost yes
const char *const XREF = "rbc_xref";
constexpr size_t MESSAGE_CAPACITY = 1024;
// The exponent of a type without the POW term: `none` in bond_coeff and data files
// (NO_POW of src/lammps/bond_wlcpow.rs).
constexpr double NO_POW = 0.0;
const char *const NO_POW_WORD = "none";
}    // namespace

BondRBCWLCPow::BondRBCWLCPow(LAMMPS *lmp) :
    Bond(lmp), coeffs(nullptr), xref_index(-1), maxbond(0), ebond(nullptr), fbond(nullptr)
{
  writedata = 1;
  reinitflag = 0;
}

BondRBCWLCPow::~BondRBCWLCPow()
{
  if (allocated) {
    memory->destroy(setflag);
    memory->sfree(coeffs);
  }
  memory->destroy(ebond);
  memory->destroy(fbond);
}

void BondRBCWLCPow::allocate()
{
  allocated = 1;
  const int np1 = atom->nbondtypes + 1;
  coeffs = static_cast<RbcWlcPowCoeff *>(
      memory->smalloc(np1 * sizeof(RbcWlcPowCoeff), "bond:rbc/wlcpow:coeffs"));
  memory->create(setflag, np1, "bond:setflag");
  for (int i = 0; i < np1; i++) {
    setflag[i] = 0;
    coeffs[i] = RbcWlcPowCoeff{0.0, 0.0, 0.0, 0.0};
  }
}

/* The reference positions of owned and ghost atoms. */
double **BondRBCWLCPow::xref()
{
  return atom->darray[xref_index];
}

RbcReport BondRBCWLCPow::report(char *buf, size_t capacity)
{
  return RbcReport{atom->tag, atom->nlocal + atom->nghost, update->ntimestep, buf, capacity};
}

/* ---------------------------------------------------------------------- */

void BondRBCWLCPow::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  const int nbondlist = neighbor->nbondlist;
  if (evflag && nbondlist > maxbond) {
    maxbond = nbondlist;
    memory->destroy(ebond);
    memory->destroy(fbond);
    memory->create(ebond, maxbond, "bond:rbc/wlcpow:ebond");
    memory->create(fbond, maxbond, "bond:rbc/wlcpow:fbond");
  }

  if (nbondlist == 0) return;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  double **x = atom->x;
  int **bondlist = neighbor->bondlist;
  // LAMMPS allocates each per-atom 2d array contiguously behind its first row.
  const RbcBondWlcPowArgs args{reinterpret_cast<const double(*)[3]>(x[0]),
                               reinterpret_cast<const double(*)[3]>(xref()[0]),
                               reinterpret_cast<double(*)[3]>(atom->f[0]),
                               nlocal,
                               nlocal + atom->nghost,
                               newton_bond,
                               reinterpret_cast<const int(*)[3]>(bondlist[0]),
                               nbondlist,
                               coeffs,
                               atom->nbondtypes,
                               evflag ? ebond : nullptr,
                               evflag ? fbond : nullptr};

  char message[MESSAGE_CAPACITY];
  const RbcReport rep = report(message, sizeof(message));
  if (rbc_bond_wlcpow_compute(&args, &rep) != RBC_OK) error->one(FLERR, message);

  if (evflag) {
    for (int n = 0; n < nbondlist; n++) {
      const int i1 = bondlist[n][0];
      const int i2 = bondlist[n][1];
      ev_tally(i1, i2, nlocal, newton_bond, ebond[n], fbond[n], x[i1][0] - x[i2][0],
               x[i1][1] - x[i2][1], x[i1][2] - x[i2][2]);
    }
  }
}

/* bond_coeff N kBT p x0 n     (WLC + POW)
   bond_coeff N kBT p x0 none  (WLC only) */

void BondRBCWLCPow::coeff(int narg, char **arg)
{
  if (narg != 5)
    error->all(FLERR,
               "Bond style rbc/wlcpow: bond_coeff needs 5 arguments (type kBT p x0 n, or type kBT "
               "p x0 none), got {}",
               narg);
  if (!allocated) allocate();

  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nbondtypes, ilo, ihi, error);

  double n = NO_POW;
  if (strcmp(arg[4], NO_POW_WORD) != 0) {
    if (!utils::is_double(arg[4]))
      error->all(FLERR,
                 "Bond style rbc/wlcpow: the repulsion exponent n must be an integer or '{}', got "
                 "'{}' (bond_coeff {})",
                 NO_POW_WORD, arg[4], arg[0]);
    n = utils::numeric(FLERR, arg[4], false, lmp);
    if (n == NO_POW)
      error->all(FLERR,
                 "Bond style rbc/wlcpow: repulsion exponent n = 0; write '{}' for springs without "
                 "the POW term (bond_coeff {})",
                 NO_POW_WORD, arg[0]);
  }
  const RbcWlcPowCoeff c{utils::numeric(FLERR, arg[1], false, lmp),
                         utils::numeric(FLERR, arg[2], false, lmp),
                         utils::numeric(FLERR, arg[3], false, lmp), n};
  char message[MESSAGE_CAPACITY];
  if (rbc_bond_wlcpow_check_coeff(&c, message, sizeof(message)) != RBC_OK)
    error->all(FLERR, "{} (bond_coeff {})", message, arg[0]);

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    coeffs[i] = c;
    setflag[i] = 1;
    count++;
  }
  if (count == 0) error->all(FLERR, "Incorrect args for bond coefficients");
}

void BondRBCWLCPow::init_style()
{
  int flag, cols, ghost;
  xref_index = atom->find_custom_ghost(XREF, flag, cols, ghost);
  if (xref_index < 0)
    error->all(FLERR,
               "Bond style rbc/wlcpow needs each atom's reference position: define "
               "'fix ID all property/atom d2_{} 3 ghost yes' and read it from the data file",
               XREF);
  if (flag != 1 || cols != 3)
    error->all(FLERR, "Bond style rbc/wlcpow: per-atom property {} must be a double array of 3 columns (d2_{} 3)",
               XREF, XREF);
  if (!ghost)
    error->all(FLERR, "Bond style rbc/wlcpow: per-atom property {} needs 'ghost yes' in its fix property/atom",
               XREF);
}

/* The longest stress-free length l0 among the springs of type i whose two atoms this rank knows
   (an estimate before ghosts exist). LAMMPS multiplies it by 1.5 or more for the communication
   cutoff it uses without a pair style, and warns when a pair cutoff is shorter. A spring can
   stretch to lm = l0/x0 (2.2 l0 in the model): see docs/styles/bond_rbc_wlcpow.md. */

double BondRBCWLCPow::equilibrium_distance(int i)
{
  double l0max = 0.0;
  if (xref_index >= 0) {
    double **xr = xref();
    for (int a = 0; a < atom->nlocal; a++) {
      for (int m = 0; m < atom->num_bond[a]; m++) {
        if (atom->bond_type[a][m] != i) continue;
        const int b = atom->map(atom->bond_atom[a][m]);
        if (b < 0) continue;
        const double dx = xr[a][0] - xr[b][0], dy = xr[a][1] - xr[b][1], dz = xr[a][2] - xr[b][2];
        l0max = std::fmax(l0max, std::sqrt(dx * dx + dy * dy + dz * dz));
      }
    }
  }
  double all;
  MPI_Allreduce(&l0max, &all, 1, MPI_DOUBLE, MPI_MAX, world);
  return all;
}

void BondRBCWLCPow::write_restart(FILE *fp)
{
  fwrite(&coeffs[1], sizeof(RbcWlcPowCoeff), atom->nbondtypes, fp);
}

void BondRBCWLCPow::read_restart(FILE *fp)
{
  allocate();
  const int n = atom->nbondtypes;
  if (comm->me == 0) utils::sfread(FLERR, &coeffs[1], sizeof(RbcWlcPowCoeff), n, fp, nullptr, error);
  MPI_Bcast(&coeffs[1], 4 * n, MPI_DOUBLE, 0, world);
  for (int i = 1; i <= n; i++) setflag[i] = 1;
}

/* Shortest round-trip formatting, so a data file reproduces the coefficients exactly. */

void BondRBCWLCPow::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nbondtypes; i++) {
    const RbcWlcPowCoeff &c = coeffs[i];
    if (c.n == NO_POW)
      utils::print(fp, "{} {} {} {} {}\n", i, c.kbt, c.p, c.x0, NO_POW_WORD);
    else
      utils::print(fp, "{} {} {} {} {}\n", i, c.kbt, c.p, c.x0, c.n);
  }
}

double BondRBCWLCPow::single(int type, double rsq, int i, int j, double &fforce)
{
  if (xref_index < 0) init_style();
  double **xr = xref();
  double energy = 0.0;
  char message[MESSAGE_CAPACITY];
  const RbcReport rep = report(message, sizeof(message));
  if (rbc_bond_wlcpow_single(&coeffs[type], reinterpret_cast<const double(*)[3]>(xr[i]),
                             reinterpret_cast<const double(*)[3]>(xr[j]), rsq, i, j, &energy,
                             &fforce, &rep) != RBC_OK)
    error->one(FLERR, message);
  return energy;
}

double BondRBCWLCPow::memory_usage()
{
  return Bond::memory_usage() + (double) (atom->nbondtypes + 1) * sizeof(RbcWlcPowCoeff) +
      2.0 * maxbond * sizeof(double);
}
