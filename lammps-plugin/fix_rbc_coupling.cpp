/* fix rbc/coupling (see fix_rbc_coupling.h). */

#include "fix_rbc_coupling.h"
#include "rbc_triangles.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "memory.h"
#include "update.h"

#include <cmath>
#include <cstring>
#include <vector>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
constexpr size_t MESSAGE_CAPACITY = 1024;
// The per-atom connection state: fix ID all property/atom i_rbc_partner i_rbc_centre i_rbc_broken
const char *const PARTNER = "rbc_partner";
const char *const CENTRE = "rbc_centre";
const char *const BROKEN = "rbc_broken";
static_assert(sizeof(tagint) == sizeof(int), "the Rust side reads atom IDs as 32-bit ints");
}    // namespace

/* fix ID group rbc/coupling angle_type N kbs K [sigma_bs S] [reaction exact|one_third]
                             [thermostat T cbs fbs seed] */

FixRBCCoupling::FixRBCCoupling(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), angle_type(0), params{}, site(nullptr), stale(true), nmax(0),
    fbuf(nullptr), energy_local(0.0), partner_index(-1), centre_index(-1), broken_index(-1), eflag_caller(0),
    peratom(lmp->memory), sending_peratom(false)
{
  const std::string usage =
      "fix ID group rbc/coupling angle_type N kbs K [sigma_bs S] [reaction exact|one_third] "
      "[thermostat T cbs fbs seed]";
  int iarg = 3;
  bool have_kbs = false;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    auto need = [&](int n) {
      if (iarg + n >= narg)
        error->all(FLERR, "Fix rbc/coupling: keyword {} needs {} value(s); usage: {}", key, n, usage);
    };
    if (key == "angle_type") {
      need(1);
      angle_type = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      iarg += 2;
    } else if (key == "kbs") {
      need(1);
      params.kbs = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      have_kbs = true;
      iarg += 2;
    } else if (key == "sigma_bs") {
      need(1);
      params.sigma_bs = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      params.breakable = 1;
      iarg += 2;
    } else if (key == "reaction") {
      need(1);
      const std::string rule = arg[iarg + 1];
      if (rule == "exact") params.one_third = 0;
      else if (rule == "one_third") params.one_third = 1;
      else error->all(FLERR, "Fix rbc/coupling: reaction must be exact or one_third, not {}", rule);
      iarg += 2;
    } else if (key == "thermostat") {
      need(4);
      const double t = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      params.cbs = utils::numeric(FLERR, arg[iarg + 2], false, lmp);
      params.fbs = utils::numeric(FLERR, arg[iarg + 3], false, lmp);
      const bigint seed = utils::bnumeric(FLERR, arg[iarg + 4], false, lmp);
      if (!(t >= 0.0)) error->all(FLERR, "Fix rbc/coupling: thermostat temperature {} must be >= 0", t);
      if (seed < 0 || seed > 4294967295LL)
        error->all(FLERR, "Fix rbc/coupling: seed {} must be an integer from 0 to 4294967295", seed);
      params.thermostat = 1;
      params.kbt = force->boltz * t;
      params.seed = static_cast<uint32_t>(seed);
      iarg += 5;
    } else {
      error->all(FLERR, "Fix rbc/coupling: unknown keyword {}; usage: {}", key, usage);
    }
  }
  if (angle_type <= 0 || !have_kbs)
    error->all(FLERR, "Fix rbc/coupling needs angle_type and kbs; usage: {}", usage);
  char message[MESSAGE_CAPACITY];
  if (rbc_coupling_check_params(&params, message, sizeof(message)) != RBC_OK)
    error->all(FLERR, message);

  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 2;
  global_freq = 1;
  extscalar = 1;
  extvector = 0;
  energy_global_flag = 1;
  virial_global_flag = 1;
  energy_peratom_flag = 1;
  virial_peratom_flag = 1;
  thermo_virial = 1;
  comm_reverse = RbcPerAtom::COLUMNS;    // the larger of the two buffers it sends back
}

FixRBCCoupling::~FixRBCCoupling()
{
  rbc_coupling_destroy(site);
  memory->destroy(fbuf);
}

int FixRBCCoupling::setmask()
{
  return POST_NEIGHBOR | MIN_POST_NEIGHBOR | PRE_REVERSE | MIN_PRE_REVERSE | POST_FORCE | MIN_POST_FORCE;
}

void FixRBCCoupling::init()
{
  if (utils::strmatch(update->integrate_style, "^respa"))
    error->all(FLERR, "Fix rbc/coupling does not support run_style respa");
  if (atom->nangletypes == 0 || angle_type > atom->nangletypes)
    error->all(FLERR, "Fix rbc/coupling: angle_type {} does not exist ({} angle types)", angle_type,
               atom->nangletypes);
  if (params.thermostat && comm->ghost_velocity == 0)
    error->all(FLERR,
               "Fix rbc/coupling with thermostat needs the velocities of ghost atoms: add "
               "'comm_modify vel yes'");
  int *indices[] = {&partner_index, &centre_index, &broken_index};
  const char *names[] = {PARTNER, CENTRE, BROKEN};
  for (int k = 0; k < 3; k++) {
    int flag, cols;
    *indices[k] = atom->find_custom(names[k], flag, cols);
    if (*indices[k] < 0 || flag != 0 || cols != 0)
      error->all(FLERR,
                 "Fix rbc/coupling needs the per-atom integer vectors i_{}, i_{} and i_{}: define "
                 "'fix ID all property/atom i_{} i_{} i_{}' and read them from the data file "
                 "(i_{} missing or not an integer vector)",
                 PARTNER, CENTRE, BROKEN, PARTNER, CENTRE, BROKEN, names[k]);
  }
  // A data file without its rbc_link section (or a read_data without 'fix ID NULL rbc_link')
  // leaves every partner 0: the cell would run uncoupled, with E_coupling = 0.
  bigint linked_local = 0, linked = 0;
  const int *partner = atom->ivector[partner_index];
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & groupbit) && partner[i] != 0) linked_local++;
  MPI_Allreduce(&linked_local, &linked, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (linked == 0)
    error->all(FLERR,
               "Fix rbc/coupling: no atom of group {} has a partner (i_{} is 0 everywhere): the "
               "data file lacks its rbc_link section, or read_data was not given 'fix ID NULL "
               "rbc_link' for it",
               group->names[igroup], PARTNER);
  gather_triangles();
  stale = true;
}

/* Every rank gets all bilayer triangles (rbc_triangles.h) and rebuilds its mesh from them. */

void FixRBCCoupling::gather_triangles()
{
  const std::vector<tagint> all = rbc_gather_triangles(lmp, angle_type, "rbc/coupling");
  const bigint total = static_cast<bigint>(all.size());

  rbc_coupling_destroy(site);
  char message[MESSAGE_CAPACITY];
  site = rbc_coupling_create(reinterpret_cast<const int(*)[3]>(all.data()),
                             static_cast<int>(total / 3), message, sizeof(message));
  if (!site) error->all(FLERR, message);
}

/* The mesh is rebuilt in the first compute after LAMMPS rebuilt its neighbour lists: only then
   do atoms change rank or local index. Setup always follows such a build. */

void FixRBCCoupling::setup(int vflag)
{
  stale = true;
  post_force(vflag);
}

void FixRBCCoupling::min_setup(int vflag)
{
  stale = true;
  min_post_force(vflag);
}

void FixRBCCoupling::post_neighbor()
{
  stale = true;
}

void FixRBCCoupling::min_post_neighbor()
{
  stale = true;
}

/* LAMMPS passes the step's eflag to pre_reverse only (as for fix cmap); post_force reads it for
   the per-atom energy. */

void FixRBCCoupling::setup_pre_reverse(int eflag, int /*vflag*/)
{
  eflag_caller = eflag;
}

void FixRBCCoupling::pre_reverse(int eflag, int /*vflag*/)
{
  eflag_caller = eflag;
}

void FixRBCCoupling::min_pre_reverse(int eflag, int /*vflag*/)
{
  eflag_caller = eflag;
}

void FixRBCCoupling::post_force(int vflag)
{
  couple(vflag, params.thermostat);
}

/* Minimisation: the elastic connection only (its force is the gradient of its energy). */

void FixRBCCoupling::min_post_force(int vflag)
{
  couple(vflag, 0);
}

RbcCouplingAtoms FixRBCCoupling::atoms_view()
{
  double half_box = INFINITY;
  for (int d = 0; d < 3; d++)
    if (domain->periodicity[d]) half_box = std::fmin(half_box, domain->prd_half[d]);
  const bool any = atom->nmax > 0;
  return RbcCouplingAtoms{any ? reinterpret_cast<const double(*)[3]>(atom->x[0]) : nullptr,
                          any ? reinterpret_cast<const double(*)[3]>(atom->v[0]) : nullptr,
                          atom->tag,
                          atom->mask,
                          groupbit,
                          atom->nlocal,
                          atom->nlocal + atom->nghost,
                          atom->ivector[partner_index],
                          atom->ivector[centre_index],
                          atom->ivector[broken_index],
                          half_box};
}

void FixRBCCoupling::couple(int vflag, int thermostat)
{
  ev_init(eflag_caller, vflag);
  eflag_caller = 0;
  const bool per_atom = eflag_atom || vflag_atom;
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  if (atom->nmax > nmax) {
    memory->destroy(fbuf);
    nmax = atom->nmax;
    memory->create(fbuf, nmax, 3, "rbc/coupling:fbuf");
  }
  const RbcCouplingAtoms atoms = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, nall, update->ntimestep, message, sizeof(message)};
  if (stale) {
    if (rbc_coupling_rebuild(site, &atoms, &rep) != RBC_OK) error->one(FLERR, message);
    stale = false;
  }
  if (nall > 0) memset(&fbuf[0][0], 0, sizeof(double) * 3 * nall);
  if (per_atom) peratom.prepare(atom->nmax, nall);
  RbcCouplingOut out{};
  if (rbc_coupling_compute(site, &atoms, &params, thermostat, update->dt,
                           nall > 0 ? reinterpret_cast<double(*)[3]>(fbuf[0]) : nullptr,
                           per_atom ? peratom.energy_rows() : nullptr,
                           per_atom ? peratom.virial_rows() : nullptr, &out, &rep) != RBC_OK)
    error->one(FLERR, message);

  // The reactions on ghost bilayer atoms, and their per-atom shares, go to their owners.
  comm->reverse_comm(this, 3);
  if (per_atom) {
    sending_peratom = true;
    comm->reverse_comm(this, RbcPerAtom::COLUMNS);
    sending_peratom = false;
    peratom.add_to(eflag_atom ? eatom : nullptr, vflag_atom ? vatom : nullptr, nlocal);
  }
  double **f = atom->f;
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < 3; k++) f[i][k] += fbuf[i][k];

  energy_local = out.energy;
  if (vflag_global)
    for (int k = 0; k < 6; k++) virial[k] += out.virial[k];
}

int FixRBCCoupling::pack_reverse_comm(int n, int first, double *buf)
{
  if (sending_peratom) return peratom.pack(n, first, buf);
  int m = 0;
  for (int i = first; i < first + n; i++)
    for (int k = 0; k < 3; k++) buf[m++] = fbuf[i][k];
  return m;
}

void FixRBCCoupling::unpack_reverse_comm(int n, int *list, double *buf)
{
  if (sending_peratom) {
    peratom.unpack(n, list, buf);
    return;
  }
  int m = 0;
  for (int i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) fbuf[list[i]][k] += buf[m++];
}

/* The elastic energy of all connections (for fix_modify energy yes and minimize). */

double FixRBCCoupling::compute_scalar()
{
  double all = 0.0;
  MPI_Allreduce(&energy_local, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

bigint FixRBCCoupling::count_connections(bool broken_only)
{
  const int *partner = atom->ivector[partner_index];
  const int *broken = atom->ivector[broken_index];
  bigint mine = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & groupbit) && partner[i] != 0 && (!broken_only || broken[i] != 0)) mine++;
  bigint all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  return all;
}

/* [1] connections broken so far, [2] connections in all (intact or broken). */

double FixRBCCoupling::compute_vector(int n)
{
  return static_cast<double>(count_connections(n == 0));
}

double FixRBCCoupling::memory_usage()
{
  return 3.0 * nmax * sizeof(double) + peratom.memory_usage();
}
