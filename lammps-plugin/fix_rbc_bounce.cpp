/* fix rbc/bounce (see fix_rbc_bounce.h). */

#include "fix_rbc_bounce.h"
#include "rbc_triangles.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "group.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"

#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
constexpr size_t MESSAGE_CAPACITY = 1024;
constexpr int SHOWN_IDS = 10;    // atom IDs per rank named in a leak error
static_assert(sizeof(tagint) == sizeof(int), "the Rust side reads atom IDs as 32-bit ints");
}    // namespace

/* fix ID group rbc/bounce angle_type N inner T outer T [check N] [leak count|error]
   [held group-ID] */

FixRBCBounce::FixRBCBounce(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), angle_type(0), inner_type(0), outer_type(0), heldbit(0),
    check_every(100), leak_error(false), site(nullptr), stale(true), ghost_cutoff(0.0),
    forwarding(POSITIONS), forced_rebuilds(0), reflections_local(0), leaked(0)
{
  const std::string usage = "fix ID group rbc/bounce angle_type N inner T outer T [check N] "
                            "[leak count|error] [held group-ID]";
  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 1 >= narg)
      error->all(FLERR, "Fix rbc/bounce: keyword {} needs a value; usage: {}", key, usage);
    const char *value = arg[iarg + 1];
    if (key == "angle_type") angle_type = utils::inumeric(FLERR, value, false, lmp);
    else if (key == "inner") inner_type = utils::inumeric(FLERR, value, false, lmp);
    else if (key == "outer") outer_type = utils::inumeric(FLERR, value, false, lmp);
    else if (key == "check") {
      check_every = utils::bnumeric(FLERR, value, false, lmp);
      if (check_every < 0) error->all(FLERR, "Fix rbc/bounce: check {} must be >= 0", check_every);
    } else if (key == "leak") {
      const std::string policy = value;
      if (policy == "count") leak_error = false;
      else if (policy == "error") leak_error = true;
      else error->all(FLERR, "Fix rbc/bounce: leak must be count or error, not {}", policy);
    } else if (key == "held") {
      const int held = group->find(value);
      if (held < 0) error->all(FLERR, "Fix rbc/bounce: held group {} does not exist", value);
      heldbit = group->bitmask[held];
    } else {
      error->all(FLERR, "Fix rbc/bounce: unknown keyword {}; usage: {}", key, usage);
    }
    iarg += 2;
  }
  if (angle_type <= 0 || inner_type <= 0 || outer_type <= 0)
    error->all(FLERR, "Fix rbc/bounce needs angle_type, inner and outer (positive types); usage: {}",
               usage);
  if (inner_type == outer_type)
    error->all(FLERR, "Fix rbc/bounce: inner and outer must be different atom types ({} given twice)",
               inner_type);
  if (leak_error && check_every == 0)
    error->all(FLERR, "Fix rbc/bounce: leak error needs check N > 0");

  vector_flag = 1;
  size_vector = 3;
  global_freq = 1;
  extvector = 0;
  restart_global = 1;
  comm_forward = 3;
  comm_reverse = 3;
  force_reneighbor = 1;
  next_reneighbor = -1;
}

FixRBCBounce::~FixRBCBounce()
{
  rbc_bounce_destroy(site);
}

int FixRBCBounce::setmask()
{
  return INITIAL_INTEGRATE | POST_INTEGRATE | POST_NEIGHBOR;
}

void FixRBCBounce::init()
{
  if (utils::strmatch(update->integrate_style, "^respa"))
    error->all(FLERR, "Fix rbc/bounce does not support run_style respa");
  if (domain->triclinic) error->all(FLERR, "Fix rbc/bounce needs an orthogonal box");
  if (comm->mode != Comm::SINGLE)
    error->all(FLERR, "Fix rbc/bounce needs comm_modify mode single (one ghost cutoff)");
  if (!atom->molecular || atom->nangletypes == 0 || angle_type > atom->nangletypes)
    error->all(FLERR, "Fix rbc/bounce: angle_type {} does not exist ({} angle types)", angle_type,
               atom->molecular ? atom->nangletypes : 0);
  for (int t : {inner_type, outer_type})
    if (t > atom->ntypes)
      error->all(FLERR, "Fix rbc/bounce: atom type {} does not exist ({} atom types)", t,
                 atom->ntypes);
  // The positions before the drift are recorded in initial_integrate, so no integrator may
  // move atoms before this fix does.
  for (int i = 0; i < modify->nfix && modify->fix[i] != this; i++)
    if (modify->fmask[i] & INITIAL_INTEGRATE)
      error->all(FLERR,
                 "Fix rbc/bounce must be defined before fix {} (style {}): it records the positions "
                 "before the drift in initial_integrate",
                 modify->fix[i]->id, modify->fix[i]->style);
  gather_triangles();
  stale = true;
}

/* Every rank gets all bilayer triangles (rbc_triangles.h) and rebuilds its mesh from them. */

void FixRBCBounce::gather_triangles()
{
  const std::vector<tagint> all = rbc_gather_triangles(lmp, angle_type, "rbc/bounce");
  const bigint total = static_cast<bigint>(all.size());

  rbc_bounce_destroy(site);
  char message[MESSAGE_CAPACITY];
  site = rbc_bounce_create(reinterpret_cast<const int(*)[3]>(all.data()),
                           static_cast<int>(total / 3), message, sizeof(message));
  if (!site) error->all(FLERR, message);
}

double FixRBCBounce::inverse_mass(int i) const
{
  const double m = atom->rmass ? atom->rmass[i] : atom->mass[atom->type[i]];
  return 1.0 / m;
}

RbcBounceAtoms FixRBCBounce::atoms_view()
{
  const bool any = atom->nmax > 0;
  RbcBounceAtoms a{any ? reinterpret_cast<double(*)[3]>(atom->x[0]) : nullptr,
                   any ? reinterpret_cast<double(*)[3]>(atom->v[0]) : nullptr,
                   atom->tag,
                   atom->type,
                   atom->mask,
                   groupbit,
                   atom->nlocal,
                   inner_type,
                   outer_type,
                   {},
                   {},
                   {},
                   atom->nlocal + atom->nghost};
  for (int d = 0; d < 3; d++) {
    a.boxlo[d] = domain->boxlo[d];
    a.boxhi[d] = domain->boxhi[d];
    a.periodic[d] = domain->periodicity[d];
  }
  return a;
}

/* After a neighbour-list build: which local atoms are bilayer vertices (refusing group atoms
   that are vertices or of another type), their inverse masses on the ghosts too, and this
   rank's instances of the triangles: for every local image of a triangle's first corner, the
   images of the other two nearest to it. */

void FixRBCBounce::rebuild()
{
  const int nall = atom->nlocal + atom->nghost;
  const RbcBounceAtoms a = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, nall, update->ntimestep, message, sizeof(message)};
  is_vertex.assign(nall, 0);
  int bad = rbc_bounce_classify(site, &a, is_vertex.data(), &rep) < 0, any_bad = 0;
  MPI_Allreduce(&bad, &any_bad, 1, MPI_INT, MPI_MAX, world);
  if (bad) error->one(FLERR, message);
  if (any_bad) error->all(FLERR, "Fix rbc/bounce: bad fix group (see the other ranks' message)");

  inverse.assign(nall, 0.0);
  for (int i = 0; i < atom->nlocal; i++)
    inverse[i] = (atom->mask[i] & heldbit) ? 0.0 : inverse_mass(i);
  forwarding = INVERSE_MASSES;
  comm->forward_comm(this, 1);

  std::vector<int> found;
  for (int i = 0; i < nall; i++) {
    if (!is_vertex[i]) continue;
    const int(*rows)[4] = nullptr;
    const int n = rbc_bounce_triangles_from(site, atom->tag[i], &rows);
    for (int k = 0; k < n; k++) {
      const int b = domain->closest_image(i, atom->map(rows[k][2]));
      const int c = domain->closest_image(i, atom->map(rows[k][3]));
      if (b < 0 || c < 0) continue;
      found.insert(found.end(), {rows[k][0], i, b, c});
    }
  }
  bad = rbc_bounce_rebuild(site, &a, reinterpret_cast<const int(*)[4]>(found.data()),
                           static_cast<int>(found.size() / 4), ghost_cutoff, &rep) != RBC_OK;
  MPI_Allreduce(&bad, &any_bad, 1, MPI_INT, MPI_MAX, world);
  if (bad) error->one(FLERR, message);
  if (any_bad) error->all(FLERR, "Fix rbc/bounce: triangles beyond the ghost atoms (see the other ranks' message)");
  stale = false;
}

/* Every rank gets the unwrapped positions of all bilayer atoms, for the leak check (and with
   `check`, the orientation check before the first run). */

void FixRBCBounce::share_vertices(int check)
{
  std::vector<int> tags;
  std::vector<double> xu;
  for (int i = 0; i < atom->nlocal; i++)
    if (is_vertex[i]) {
      tags.push_back(atom->tag[i]);
      xu.resize(xu.size() + 3);
      domain->unmap(atom->x[i], atom->image[i], &xu[xu.size() - 3]);
    }
  const int n = static_cast<int>(tags.size());
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs), counts3(comm->nprocs),
      displs3(comm->nprocs);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  int total = 0;
  for (int p = 0; p < comm->nprocs; p++) {
    displs[p] = total;
    counts3[p] = 3 * counts[p];
    displs3[p] = 3 * total;
    total += counts[p];
  }
  std::vector<int> all_tags(total);
  std::vector<double> all_x(3 * total);
  MPI_Allgatherv(tags.data(), n, MPI_INT, all_tags.data(), counts.data(), displs.data(), MPI_INT,
                 world);
  MPI_Allgatherv(xu.data(), 3 * n, MPI_DOUBLE, all_x.data(), counts3.data(), displs3.data(),
                 MPI_DOUBLE, world);
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal, update->ntimestep, message, sizeof(message)};
  // Every rank sees the same vertices, so all fail alike.
  if (rbc_bounce_whole(site, check, all_tags.data(),
                       reinterpret_cast<const double(*)[3]>(all_x.data()), total,
                       &rep) != RBC_OK)
    error->all(FLERR, message);
}

void FixRBCBounce::setup(int)
{
  ghost_cutoff = comm->get_comm_cutoff();
  rebuild();
  share_vertices(1);
}

void FixRBCBounce::post_neighbor()
{
  stale = true;
}

/* Before fix nve's drift: the membrane and the fluid as they are (the ghosts are current). */

void FixRBCBounce::initial_integrate(int)
{
  if (stale) rebuild();
  const RbcBounceAtoms a = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, a.nall, update->ntimestep, message, sizeof(message)};
  if (rbc_bounce_record(site, &a, inverse.data(), &rep) != RBC_OK) error->one(FLERR, message);
}

/* After the drift: the bilayer atoms' new positions to their ghosts, the bounce of this rank's
   fluid atoms, the reactions on ghosts to their owners, who apply them. */

void FixRBCBounce::post_integrate()
{
  forwarding = POSITIONS;
  comm->forward_comm(this, 3);
  const RbcBounceAtoms a = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, a.nall, update->ntimestep, message, sizeof(message)};
  reactions.resize(3 * static_cast<size_t>(a.nall));
  int64_t count = 0;
  RbcBounceReach reach{};
  if (rbc_bounce_apply(site, &a, inverse.data(), update->dt,
                       reinterpret_cast<double(*)[3]>(reactions.data()), &count, &reach,
                       &rep) != RBC_OK)
    error->one(FLERR, message);
  reflections_local += count;
  comm->reverse_comm(this, 3);
  double **v = atom->v;
  for (int i = 0; i < atom->nlocal; i++)
    if (is_vertex[i])
      for (int k = 0; k < 3; k++) v[i][k] += reactions[3 * i + k] * inverse[i];
  check_reach(reach);
  if (check_every > 0 && update->ntimestep % check_every == 0) {
    share_vertices(0);
    check_leaks();
  }
}

/* Stops the run when the ghost cutoff may have missed a corner of a triangle that a fluid atom
   could hit (src/lammps/fix_bounce.rs, Reach), and forces a neighbor-list build before it
   could: one MPI_Allreduce of five numbers per step. */

void FixRBCBounce::check_reach(const RbcBounceReach &mine)
{
  RbcBounceReach all{};
  MPI_Allreduce(&mine, &all, 5, MPI_DOUBLE, MPI_MAX, world);
  const double needed = all.edge + all.fluid_since_build + all.vertex_since_build;
  if (needed > ghost_cutoff)
    error->all(FLERR,
               "Fix rbc/bounce: on step {}, the ghost cutoff {} is shorter than the {:.6g} the "
               "bounce needs (along an axis: longest bilayer edge {:.6g} + longest displacements "
               "of a fluid and a bilayer atom since the neighbor list build {:.6g} + {:.6g}): set "
               "comm_modify cutoff {:.6g} (longest edge + skin + 2 x the longest steps) or more",
               update->ntimestep, ghost_cutoff, needed, all.edge, all.fluid_since_build,
               all.vertex_since_build,
               all.edge + neighbor->skin + 2.0 * (all.fluid_step + all.vertex_step));
  // The next step needs up to one more step of each, and the edges may grow by two bilayer
  // steps: rather than reach the cutoff, rebuild the neighbor lists at the end of this step,
  // which resets the displacements.
  if (needed + all.fluid_step + 3.0 * all.vertex_step > ghost_cutoff) {
    next_reneighbor = update->ntimestep;
    forced_rebuilds++;
  }
}

/* The winding-number side test of every fluid atom; with leak error, stops naming them. */

void FixRBCBounce::check_leaks()
{
  const RbcBounceAtoms a = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal, update->ntimestep, message, sizeof(message)};
  int ids[SHOWN_IDS] = {0};
  int64_t mine = 0;
  if (rbc_bounce_leaks(site, &a, ids, SHOWN_IDS, &mine, &rep) != RBC_OK)
    error->one(FLERR, message);
  bigint local = mine;
  MPI_Allreduce(&local, &leaked, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (leaked == 0 || !leak_error) return;
  std::vector<int> all(SHOWN_IDS * comm->nprocs);
  MPI_Allgather(ids, SHOWN_IDS, MPI_INT, all.data(), SHOWN_IDS, MPI_INT, world);
  std::string named;
  int shown = 0;
  for (int id : all)
    if (id != 0 && shown < SHOWN_IDS) {
      named += " " + std::to_string(id);
      shown++;
    }
  error->all(FLERR,
             "Fix rbc/bounce: on step {}, {} fluid atoms are on the wrong side of a membrane (atom "
             "IDs{}{})",
             update->ntimestep, leaked, named, leaked > shown ? " ..." : "");
}

/* [1] bounces since the fix was defined, [2] fluid atoms on the wrong side at the latest check,
   [3] neighbor-list builds the fix forced (the same on all ranks). */

double FixRBCBounce::compute_vector(int n)
{
  if (n == 1) return static_cast<double>(leaked);
  if (n == 2) return static_cast<double>(forced_rebuilds);
  bigint all = 0;
  MPI_Allreduce(&reflections_local, &all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  return static_cast<double>(all);
}

/* The restart file keeps the bounce count (all ranks) and the latest leak count, so that f_ID
   goes on counting after read_restart and a fix of the same ID and style. */

void FixRBCBounce::write_restart(FILE *fp)
{
  bigint counts[2] = {0, leaked};
  MPI_Allreduce(&reflections_local, &counts[0], 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (comm->me == 0) {
    const int size = sizeof(counts);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(counts, sizeof(bigint), 2, fp);
  }
}

void FixRBCBounce::restart(char *buf)
{
  bigint counts[2];
  std::memcpy(counts, buf, sizeof(counts));
  reflections_local = comm->me == 0 ? counts[0] : 0;
  leaked = counts[1];
}

/* Forward: the inverse masses (after a rebuild) or the positions after the drift (each step) of
   the bilayer atoms, with the periodic shift as AtomVec sends x; the other atoms send nothing
   (both sides know which atoms are vertices from their atom IDs). */

int FixRBCBounce::pack_forward_comm(int n, int *list, double *buf, int pbc_flag, int *pbc)
{
  int m = 0;
  if (forwarding == INVERSE_MASSES) {
    for (int k = 0; k < n; k++)
      if (is_vertex[list[k]]) buf[m++] = inverse[list[k]];
    return m;
  }
  double shift[3] = {0.0, 0.0, 0.0};
  if (pbc_flag)
    for (int d = 0; d < 3; d++) shift[d] = pbc[d] * domain->prd[d];
  double **x = atom->x;
  for (int k = 0; k < n; k++) {
    const int j = list[k];
    if (!is_vertex[j]) continue;
    for (int d = 0; d < 3; d++) buf[m++] = x[j][d] + shift[d];
  }
  return m;
}

void FixRBCBounce::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  double **x = atom->x;
  for (int i = first; i < first + n; i++) {
    if (!is_vertex[i]) continue;
    if (forwarding == INVERSE_MASSES) inverse[i] = buf[m++];
    else
      for (int d = 0; d < 3; d++) x[i][d] = buf[m++];
  }
}

/* Reverse: the reaction impulses on ghost bilayer atoms, added to their owners'. */

int FixRBCBounce::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++)
    if (is_vertex[i])
      for (int k = 0; k < 3; k++) buf[m++] = reactions[3 * i + k];
  return m;
}

void FixRBCBounce::unpack_reverse_comm(int n, int *list, double *buf)
{
  int m = 0;
  for (int k = 0; k < n; k++) {
    const int j = list[k];
    if (is_vertex[j])
      for (int d = 0; d < 3; d++) reactions[3 * j + d] += buf[m++];
  }
}
