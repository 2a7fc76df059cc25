/* fix rbc/wall (see fix_rbc_wall.h). */

#include "fix_rbc_wall.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "update.h"

#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
constexpr size_t MESSAGE_CAPACITY = 1024;
}

/* fix ID group rbc/wall axis x|y|z lo POS VX VY VZ hi POS VX VY VZ */

FixRBCWall::FixRBCWall(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), params{}, bounces_local(0)
{
  const std::string usage = "fix ID group rbc/wall axis x|y|z lo POS VX VY VZ hi POS VX VY VZ";
  bool have[3] = {false, false, false};
  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    auto need = [&](int n) {
      if (iarg + n >= narg)
        error->all(FLERR, "Fix rbc/wall: keyword {} needs {} value(s); usage: {}", key, n, usage);
    };
    if (key == "axis") {
      need(1);
      const std::string a = arg[iarg + 1];
      if (a == "x") params.axis = 0;
      else if (a == "y") params.axis = 1;
      else if (a == "z") params.axis = 2;
      else error->all(FLERR, "Fix rbc/wall: axis must be x, y or z, not {}", a);
      have[0] = true;
      iarg += 2;
    } else if (key == "lo" || key == "hi") {
      need(4);
      double *pos = key == "lo" ? &params.lo : &params.hi;
      double *vel = key == "lo" ? params.lo_velocity : params.hi_velocity;
      *pos = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      for (int k = 0; k < 3; k++) vel[k] = utils::numeric(FLERR, arg[iarg + 2 + k], false, lmp);
      have[key == "lo" ? 1 : 2] = true;
      iarg += 5;
    } else {
      error->all(FLERR, "Fix rbc/wall: unknown keyword {}; usage: {}", key, usage);
    }
  }
  if (!have[0] || !have[1] || !have[2])
    error->all(FLERR, "Fix rbc/wall needs axis, lo and hi; usage: {}", usage);
  read_box();

  scalar_flag = 1;
  global_freq = 1;
  extscalar = 0;
  restart_global = 1;
}

int FixRBCWall::setmask()
{
  return POST_INTEGRATE;
}

/* The walls are checked against the box as it is now (init runs before every run). */

void FixRBCWall::read_box()
{
  for (int d = 0; d < 3; d++) {
    params.boxlo[d] = domain->boxlo[d];
    params.boxhi[d] = domain->boxhi[d];
    params.periodic[d] = domain->periodicity[d];
  }
  if (domain->triclinic) error->all(FLERR, "Fix rbc/wall needs an orthogonal box");
  char message[MESSAGE_CAPACITY];
  if (rbc_wall_check(&params, message, sizeof(message)) != RBC_OK) error->all(FLERR, message);
}

void FixRBCWall::init()
{
  if (utils::strmatch(update->integrate_style, "^respa"))
    error->all(FLERR, "Fix rbc/wall does not support run_style respa");
  read_box();
}

/* After fix nve's drift x += v dt: the position before it is x - v dt. */

void FixRBCWall::post_integrate()
{
  const int nlocal = atom->nlocal;
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, nlocal, update->ntimestep, message, sizeof(message)};
  int64_t count = 0;
  const bool any = nlocal > 0;
  if (rbc_wall_apply(&params, any ? reinterpret_cast<double(*)[3]>(atom->x[0]) : nullptr,
                     any ? reinterpret_cast<double(*)[3]>(atom->v[0]) : nullptr, atom->mask,
                     groupbit, nlocal, update->dt, &count, &rep) != RBC_OK)
    error->one(FLERR, message);
  bounces_local += count;
}

/* The restart file keeps the bounce count (all ranks), so that f_ID goes on counting after
   read_restart and a fix of the same ID and style. */

void FixRBCWall::write_restart(FILE *fp)
{
  bigint all = 0;
  MPI_Allreduce(&bounces_local, &all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (comm->me == 0) {
    const int size = sizeof(bigint);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(&all, sizeof(bigint), 1, fp);
  }
}

void FixRBCWall::restart(char *buf)
{
  bigint all;
  std::memcpy(&all, buf, sizeof(bigint));
  bounces_local = comm->me == 0 ? all : 0;
}

/* The number of bounces since the fix was defined, all ranks. */

double FixRBCWall::compute_scalar()
{
  bigint all = 0;
  MPI_Allreduce(&bounces_local, &all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  return static_cast<double>(all);
}
