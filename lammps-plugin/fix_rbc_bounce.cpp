/* fix rbc/bounce (see fix_rbc_bounce.h). */

#include "fix_rbc_bounce.h"
#include "rbc_triangles.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "group.h"
#include "modify.h"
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
    check_every(100), leak_error(false), site(nullptr), stale(true), reflections_local(0),
    leaked(0)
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
  size_vector = 2;
  global_freq = 1;
  extvector = 0;
  restart_global = 1;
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
  int sizes[2];
  rbc_bounce_sizes(site, sizes);
  reactions.assign(3 * static_cast<size_t>(sizes[0]), 0.0);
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
                   {}};
  for (int d = 0; d < 3; d++) {
    a.boxlo[d] = domain->boxlo[d];
    a.boxhi[d] = domain->boxhi[d];
    a.periodic[d] = domain->periodicity[d];
  }
  return a;
}

/* The owned bilayer atoms; also refuses group atoms that are vertices or of another type. */

void FixRBCBounce::find_vertices()
{
  const RbcBounceAtoms a = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal, update->ntimestep, message, sizeof(message)};
  vertices.resize(atom->nlocal);
  const int n = rbc_bounce_local_vertices(site, &a, vertices.data(), &rep);
  int bad = n < 0, any_bad = 0;
  MPI_Allreduce(&bad, &any_bad, 1, MPI_INT, MPI_MAX, world);
  if (bad) error->one(FLERR, message);
  if (any_bad) error->all(FLERR, "Fix rbc/bounce: bad fix group (see the other ranks' message)");
  vertices.resize(n);
  stale = false;
}

/* Every rank gets the unwrapped positions (before or after the drift) and the inverse masses (0
   for held atoms) of all bilayer atoms. */

void FixRBCBounce::share_vertices(int after, int check)
{
  const int n = static_cast<int>(vertices.size());
  std::vector<int> tags(n);
  std::vector<double> xu(4 * n);
  for (int k = 0; k < n; k++) {
    const int i = vertices[k];
    tags[k] = atom->tag[i];
    domain->unmap(atom->x[i], atom->image[i], &xu[4 * k]);
    xu[4 * k + 3] = (atom->mask[i] & heldbit) ? 0.0 : inverse_mass(i);
  }
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs), counts3(comm->nprocs),
      displs3(comm->nprocs);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  int total = 0;
  for (int p = 0; p < comm->nprocs; p++) {
    displs[p] = total;
    counts3[p] = 4 * counts[p];
    displs3[p] = 4 * total;
    total += counts[p];
  }
  std::vector<int> all_tags(total);
  std::vector<double> all_x(4 * total);
  MPI_Allgatherv(tags.data(), n, MPI_INT, all_tags.data(), counts.data(), displs.data(), MPI_INT,
                 world);
  MPI_Allgatherv(xu.data(), 4 * n, MPI_DOUBLE, all_x.data(), counts3.data(), displs3.data(),
                 MPI_DOUBLE, world);
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal, update->ntimestep, message, sizeof(message)};
  // Every rank sees the same vertices, so all fail alike.
  if (rbc_bounce_vertices(site, after, check, all_tags.data(),
                          reinterpret_cast<const double(*)[4]>(all_x.data()), total,
                          &rep) != RBC_OK)
    error->all(FLERR, message);
}

void FixRBCBounce::setup(int)
{
  find_vertices();
  share_vertices(1, 1);
}

void FixRBCBounce::post_neighbor()
{
  stale = true;
}

/* Before fix nve's drift: the membrane and the fluid as they are. */

void FixRBCBounce::initial_integrate(int)
{
  if (stale) find_vertices();
  share_vertices(0, 0);
  const RbcBounceAtoms a = atoms_view();
  rbc_bounce_record(site, &a);
}

/* After the drift: bounce this rank's fluid atoms, sum the reactions on the bilayer vertices
   over all ranks (the one collective of the reaction) and apply them to the owned vertices. */

void FixRBCBounce::post_integrate()
{
  share_vertices(1, 0);
  const RbcBounceAtoms a = atoms_view();
  char message[MESSAGE_CAPACITY];
  const RbcReport rep{atom->tag, atom->nlocal, update->ntimestep, message, sizeof(message)};
  std::vector<double> inverse(atom->nlocal);
  for (int i = 0; i < atom->nlocal; i++) inverse[i] = inverse_mass(i);
  int64_t count = 0;
  auto rows = reinterpret_cast<double(*)[3]>(reactions.data());
  if (rbc_bounce_apply(site, &a, inverse.data(), update->dt, rows, &count, &rep) != RBC_OK)
    error->one(FLERR, message);
  reflections_local += count;
  MPI_Allreduce(MPI_IN_PLACE, reactions.data(), static_cast<int>(reactions.size()), MPI_DOUBLE,
                MPI_SUM, world);
  if (rbc_bounce_react(site, &a, vertices.data(), static_cast<int>(vertices.size()), rows, &rep) !=
      RBC_OK)
    error->one(FLERR, message);
  if (check_every > 0 && update->ntimestep % check_every == 0) check_leaks();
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

/* [1] bounces since the fix was defined, [2] fluid atoms on the wrong side at the latest check. */

double FixRBCBounce::compute_vector(int n)
{
  if (n == 1) return static_cast<double>(leaked);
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
