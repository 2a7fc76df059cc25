/* angle_style rbc/area (see angle_rbc_area.h). */

#include "angle_rbc_area.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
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
// The keyword of the form with one C per triangle: angle_coeff N kl prestress f T
const char *const PRESTRESS = "prestress";
}    // namespace

AngleRBCArea::AngleRBCArea(LAMMPS *lmp) :
    Angle(lmp), coeffs(nullptr), xref_index(-1), maxangle(0), eangle(nullptr), fangle(nullptr)
{
  writedata = 1;
  reinitflag = 0;
}

AngleRBCArea::~AngleRBCArea()
{
  if (allocated) {
    memory->destroy(setflag);
    memory->sfree(coeffs);
  }
  memory->destroy(eangle);
  memory->sfree(fangle);
}

void AngleRBCArea::allocate()
{
  allocated = 1;
  const int np1 = atom->nangletypes + 1;
  coeffs = static_cast<RbcAreaCoeff *>(
      memory->smalloc(np1 * sizeof(RbcAreaCoeff), "angle:rbc/area:coeffs"));
  memory->create(setflag, np1, "angle:setflag");
  for (int i = 0; i < np1; i++) {
    setflag[i] = 0;
    coeffs[i] = RbcAreaCoeff{0.0, 0.0, 0.0, 0.0, 0.0};
  }
}

/* ---------------------------------------------------------------------- */

void AngleRBCArea::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  const int nanglelist = neighbor->nanglelist;
  if (evflag && nanglelist > maxangle) {
    maxangle = nanglelist;
    memory->destroy(eangle);
    memory->sfree(fangle);
    memory->create(eangle, maxangle, "angle:rbc/area:eangle");
    fangle = static_cast<double(*)[6]>(
        memory->smalloc(maxangle * sizeof(double[6]), "angle:rbc/area:fangle"));
  }
  if (nanglelist == 0) return;

  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  double **x = atom->x;
  int **anglelist = neighbor->anglelist;
  // LAMMPS allocates each per-atom 2d array contiguously behind its first row.
  const RbcAngleAreaArgs args{reinterpret_cast<const double(*)[3]>(x[0]),
                              reinterpret_cast<const double(*)[3]>(atom->darray[xref_index][0]),
                              reinterpret_cast<double(*)[3]>(atom->f[0]),
                              nlocal,
                              nlocal + atom->nghost,
                              newton_bond,
                              reinterpret_cast<const int(*)[4]>(anglelist[0]),
                              nanglelist,
                              coeffs,
                              atom->nangletypes,
                              evflag ? eangle : nullptr,
                              evflag ? fangle : nullptr};
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, nlocal + atom->nghost, update->ntimestep, message, sizeof(message)};
  if (rbc_angle_area_compute(&args, &rep) != RBC_OK) error->one(FLERR, message);

  if (evflag) {
    for (int n = 0; n < nanglelist; n++) {
      const int i1 = anglelist[n][0], i2 = anglelist[n][1], i3 = anglelist[n][2];
      ev_tally(i1, i2, i3, nlocal, newton_bond, eangle[n], fangle[n], fangle[n] + 3,
               x[i1][0] - x[i2][0], x[i1][1] - x[i2][1], x[i1][2] - x[i2][2],
               x[i3][0] - x[i2][0], x[i3][1] - x[i2][1], x[i3][2] - x[i2][2]);
    }
  }
}

/* angle_coeff N kl C                (one C for every triangle of the type)
   angle_coeff N kl prestress f T    (one C per triangle, from its reference shape) */

void AngleRBCArea::coeff(int narg, char **arg)
{
  const bool prestress = narg >= 3 && strcmp(arg[2], PRESTRESS) == 0;
  if (narg != (prestress ? 5 : 3))
    error->all(FLERR,
               "Angle style rbc/area: angle_coeff needs 'type kl C' or 'type kl {} f T', got {} "
               "arguments",
               PRESTRESS, narg);
  if (!allocated) allocate();

  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nangletypes, ilo, ihi, error);
  const double kl = utils::numeric(FLERR, arg[1], false, lmp);
  const RbcAreaCoeff c = prestress
      ? RbcAreaCoeff{kl, 0.0, 1.0, utils::numeric(FLERR, arg[3], false, lmp),
                     utils::numeric(FLERR, arg[4], false, lmp)}
      : RbcAreaCoeff{kl, utils::numeric(FLERR, arg[2], false, lmp), 0.0, 0.0, 0.0};
  char message[MESSAGE_CAPACITY];
  if (rbc_angle_area_check_coeff(&c, message, sizeof(message)) != RBC_OK)
    error->all(FLERR, "{} (angle_coeff {})", message, arg[0]);

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    coeffs[i] = c;
    setflag[i] = 1;
    count++;
  }
  if (count == 0) error->all(FLERR, "Incorrect args for angle coefficients");
}

void AngleRBCArea::init_style()
{
  int flag, cols, ghost;
  xref_index = atom->find_custom_ghost(XREF, flag, cols, ghost);
  if (xref_index < 0)
    error->all(FLERR,
               "Angle style rbc/area needs each atom's reference position: define "
               "'fix ID all property/atom d2_{} 3 ghost yes' and read it from the data file",
               XREF);
  if (flag != 1 || cols != 3)
    error->all(FLERR, "Angle style rbc/area: per-atom property {} must be a double array of 3 columns (d2_{} 3)",
               XREF, XREF);
  if (!ghost)
    error->all(FLERR, "Angle style rbc/area: per-atom property {} needs 'ghost yes' in its fix property/atom",
               XREF);
}

/* A triangle has no single rest angle; callers that ask (e.g. fix shake) get the equilateral 60 degrees. */

double AngleRBCArea::equilibrium_angle(int /*type*/)
{
  return M_PI / 3.0;
}

void AngleRBCArea::write_restart(FILE *fp)
{
  fwrite(&coeffs[1], sizeof(RbcAreaCoeff), atom->nangletypes, fp);
}

void AngleRBCArea::read_restart(FILE *fp)
{
  allocate();
  const int n = atom->nangletypes;
  if (comm->me == 0) utils::sfread(FLERR, &coeffs[1], sizeof(RbcAreaCoeff), n, fp, nullptr, error);
  MPI_Bcast(&coeffs[1], 5 * n, MPI_DOUBLE, 0, world);
  for (int i = 1; i <= n; i++) setflag[i] = 1;
}

/* Shortest round-trip formatting, so a data file reproduces the coefficients exactly. */

void AngleRBCArea::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nangletypes; i++) {
    const RbcAreaCoeff &c = coeffs[i];
    if (c.prestress != 0.0)
      utils::print(fp, "{} {} {} {} {}\n", i, c.kl, PRESTRESS, c.f, c.tension);
    else
      utils::print(fp, "{} {} {}\n", i, c.kl, c.c);
  }
}

/* The energy of one triangle (used by compute angle/local), positions minimum-imaged about i2. */

double AngleRBCArea::single(int type, int i1, int i2, int i3)
{
  if (xref_index < 0) init_style();
  double **x = atom->x;
  double **xr = atom->darray[xref_index];
  double tri[3][3], ref[3][3];
  for (int k = 0; k < 3; k++) {
    tri[1][k] = x[i2][k];
    ref[0][k] = xr[i1][k];
    ref[1][k] = xr[i2][k];
    ref[2][k] = xr[i3][k];
  }
  double d1[3] = {x[i1][0] - x[i2][0], x[i1][1] - x[i2][1], x[i1][2] - x[i2][2]};
  double d3[3] = {x[i3][0] - x[i2][0], x[i3][1] - x[i2][1], x[i3][2] - x[i2][2]};
  domain->minimum_image(FLERR, d1);
  domain->minimum_image(FLERR, d3);
  for (int k = 0; k < 3; k++) {
    tri[0][k] = x[i2][k] + d1[k];
    tri[2][k] = x[i2][k] + d3[k];
  }
  const int atoms[3] = {i1, i2, i3};
  double energy = 0.0;
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal + atom->nghost, update->ntimestep, message, sizeof(message)};
  if (rbc_angle_area_single(&coeffs[type], tri, ref, atoms, &energy, &rep) != RBC_OK)
    error->one(FLERR, message);
  return energy;
}

double AngleRBCArea::memory_usage()
{
  return Angle::memory_usage() + (double) (atom->nangletypes + 1) * sizeof(RbcAreaCoeff) +
      7.0 * maxangle * sizeof(double);
}
