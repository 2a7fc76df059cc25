/* fix rbc/pipette (see fix_rbc_pipette.h). */

#include "fix_rbc_pipette.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "neighbor.h"
#include "update.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
constexpr size_t MESSAGE_CAPACITY = 1024;
// Global vector: L, suction force x y z, contact force x y z.
constexpr int NVECTOR = 7;
const char *const USAGE = "fix ID group rbc/pipette angle-type mouth mx my mz axis ax ay az radius Rp "
                          "rim R k K delta D [dp DP]";
}    // namespace

FixRBCPipette::FixRBCPipette(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), angle_type(0), coeff{}, length(0.0), local{}, total{}, reduced(false),
    peratom(lmp->memory)
{
  if (narg < 4) error->all(FLERR, "Fix rbc/pipette: too few arguments; usage: {}", USAGE);
  angle_type = utils::inumeric(FLERR, arg[3], false, lmp);
  if (angle_type < 1 || angle_type > atom->nangletypes)
    error->all(FLERR, "Fix rbc/pipette reads the bilayer triangles as angles: angle type {} is not "
                      "between 1 and the number of angle types, {}", angle_type, atom->nangletypes);
  // Required keywords: mouth, axis, radius, rim, k, delta; dp defaults to 0.
  bool seen[6] = {false, false, false, false, false, false};
  const char *required[6] = {"mouth", "axis", "radius", "rim", "k", "delta"};
  for (int iarg = 4; iarg < narg;) {
    const char *key = arg[iarg];
    const bool vector = strcmp(key, "mouth") == 0 || strcmp(key, "axis") == 0;
    const int nvalues = vector ? 3 : 1;
    if (iarg + nvalues >= narg)
      error->all(FLERR, "Fix rbc/pipette: keyword {} needs {} value(s); usage: {}", key, nvalues, USAGE);
    double v[3];
    for (int k = 0; k < nvalues; k++) v[k] = utils::numeric(FLERR, arg[iarg + 1 + k], false, lmp);
    int which = -1;
    for (int k = 0; k < 6; k++)
      if (strcmp(key, required[k]) == 0) which = k;
    if (which == 0) std::memcpy(coeff.mouth, v, sizeof(v));
    else if (which == 1) std::memcpy(coeff.axis, v, sizeof(v));
    else if (which == 2) coeff.radius = v[0];
    else if (which == 3) coeff.rim = v[0];
    else if (which == 4) coeff.k = v[0];
    else if (which == 5) coeff.delta = v[0];
    else if (strcmp(key, "dp") == 0) coeff.dp = v[0];
    else error->all(FLERR, "Fix rbc/pipette: unknown keyword {}; usage: {}", key, USAGE);
    if (which >= 0) seen[which] = true;
    iarg += 1 + nvalues;
  }
  for (int k = 0; k < 6; k++)
    if (!seen[k]) error->all(FLERR, "Fix rbc/pipette: keyword {} is missing; usage: {}", required[k], USAGE);
  check_coeff();

  scalar_flag = 1;
  extscalar = 1;
  vector_flag = 1;
  size_vector = NVECTOR;
  extvector = -1;    // L is intensive, the forces extensive
  extlist = new int[NVECTOR]{0, 1, 1, 1, 1, 1, 1};
  global_freq = 1;
  energy_global_flag = 1;
  virial_global_flag = 1;
  energy_peratom_flag = 1;
  virial_peratom_flag = 1;
  comm_reverse = RbcPerAtom::COLUMNS;
  // An external load, as LAMMPS's walls: energy and virial reach thermo and minimize only with
  // fix_modify energy yes / virial yes.
  dynamic_group_allow = 0;
}

void FixRBCPipette::check_coeff()
{
  char message[MESSAGE_CAPACITY];
  if (rbc_fix_pipette_check_coeff(&coeff, message, sizeof(message)) != RBC_OK) error->all(FLERR, message);
}

int FixRBCPipette::setmask()
{
  // pre_reverse: the suction forces on ghost atoms (newton_bond on) are added before LAMMPS's
  // reverse communication sums them into their owners.
  return PRE_REVERSE | MIN_PRE_REVERSE;
}

void FixRBCPipette::init()
{
  if (!force->angle)
    error->all(FLERR, "Fix rbc/pipette reads the bilayer triangles from the angle list: define an "
                      "angle style (e.g. angle_style rbc/area, or zero) for angle type {}", angle_type);
}

/* fix_modify ID dp value: a new suction pressure (between runs or minimizations). */

int FixRBCPipette::modify_param(int narg, char **arg)
{
  if (strcmp(arg[0], "dp") != 0) return 0;
  if (narg < 2) error->all(FLERR, "fix_modify {} dp needs a value", id);
  coeff.dp = utils::numeric(FLERR, arg[1], false, lmp);
  check_coeff();
  return 2;
}

void FixRBCPipette::setup_pre_reverse(int eflag, int vflag)
{
  apply(eflag, vflag);
}

void FixRBCPipette::pre_reverse(int eflag, int vflag)
{
  apply(eflag, vflag);
}

void FixRBCPipette::min_pre_reverse(int eflag, int vflag)
{
  apply(eflag, vflag);
}

/* One force evaluation: this rank's largest axial coordinate, one MPI_Allreduce (MAX) for the
   aspiration length, then the contact and suction forces and this rank's virial. */

void FixRBCPipette::apply(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  const bool per_atom = eflag_atom || vflag_atom;
  if (per_atom) peratom.prepare(atom->nmax, atom->nlocal + atom->nghost);
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal + atom->nghost, update->ntimestep, message, sizeof(message)};

  const int nlocal = atom->nlocal;
  shift.resize(3 * static_cast<size_t>(nlocal > 0 ? nlocal : 1));
  const imageint *image = atom->image;
  const double *h = domain->h;
  for (int i = 0; i < nlocal; i++) {
    const int xbox = (image[i] & IMGMASK) - IMGMAX;
    const int ybox = (image[i] >> IMGBITS & IMGMASK) - IMGMAX;
    const int zbox = (image[i] >> IMG2BITS) - IMGMAX;
    shift[3 * i] = h[0] * xbox + h[5] * ybox + h[4] * zbox;
    shift[3 * i + 1] = h[1] * ybox + h[3] * zbox;
    shift[3 * i + 2] = h[2] * zbox;
  }
  const RbcFixPipetteArgs a{reinterpret_cast<const double(*)[3]>(atom->x[0]),
                            reinterpret_cast<const double(*)[3]>(shift.data()),
                            reinterpret_cast<double(*)[3]>(atom->f[0]),
                            atom->mask,
                            groupbit,
                            nlocal,
                            atom->nlocal + atom->nghost,
                            force->newton_bond,
                            neighbor->nanglelist ? reinterpret_cast<const int(*)[4]>(neighbor->anglelist[0])
                                                 : nullptr,
                            neighbor->nanglelist,
                            angle_type,
                            per_atom ? peratom.energy_rows() : nullptr,
                            per_atom ? peratom.virial_rows() : nullptr};

  double mine = 0.0;
  if (rbc_fix_pipette_length(&coeff, &a, &mine, &rep) != RBC_OK) error->one(FLERR, message);
  MPI_Allreduce(&mine, &length, 1, MPI_DOUBLE, MPI_MAX, world);
  if (std::isinf(length))
    error->all(FLERR, "Fix rbc/pipette {}: no angles of type {} with all three atoms in group {}: no "
                      "bilayer triangles for the suction", id, angle_type, group->names[igroup]);

  if (rbc_fix_pipette_forces(&coeff, &a, length, local, &rep) != RBC_OK) error->one(FLERR, message);
  reduced = false;
  if (vflag_global)
    for (int k = 0; k < 6; k++) virial[k] += local[1 + k];
  if (per_atom) {
    // With newton_bond on, ghost atoms got suction shares: send them to their owners.
    if (force->newton_bond) comm->reverse_comm(this);
    peratom.add_to(eflag_atom ? eatom : nullptr, vflag_atom ? vatom : nullptr, nlocal);
  }
}

int FixRBCPipette::pack_reverse_comm(int n, int first, double *buf)
{
  return peratom.pack(n, first, buf);
}

void FixRBCPipette::unpack_reverse_comm(int n, int *list, double *buf)
{
  peratom.unpack(n, list, buf);
}

void FixRBCPipette::reduce()
{
  if (reduced) return;
  MPI_Allreduce(local, total, RBC_PIPETTE_TOTALS, MPI_DOUBLE, MPI_SUM, world);
  reduced = true;
}

/* The contact energy (the suction has none). */

double FixRBCPipette::compute_scalar()
{
  reduce();
  return total[0];
}

/* 1: aspiration length L; 2-4: total suction force; 5-7: total contact force. */

double FixRBCPipette::compute_vector(int n)
{
  if (n == 0) return length;
  reduce();
  return n > 0 && n < NVECTOR ? total[6 + n] : 0.0;
}
