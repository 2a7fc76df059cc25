/* fix rbc/volume (see fix_rbc_volume.h). */

#include "fix_rbc_volume.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "memory.h"
#include "neighbor.h"
#include "update.h"

#include <algorithm>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
const char *const XREF = "rbc_xref";
constexpr size_t MESSAGE_CAPACITY = 1024;
// Columns of the global array, one row per cell.
constexpr int NCOLUMNS = 8;
}    // namespace

/* fix ID group rbc/volume angle-type keyword value ...   keywords: ka, kv, vratio */

FixRBCVolume::FixRBCVolume(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), angle_type(0), coeff{0.0, 0.0, 1.0}, xref_index(-1), cells_ready(false),
    energy_total(0.0), peratom(lmp->memory)
{
  const char *usage = "fix ID group rbc/volume angle-type ka KA kv KV [vratio R]";
  if (narg < 6) error->all(FLERR, "Fix rbc/volume: too few arguments; usage: {}", usage);
  if (!atom->molecule_flag)
    error->all(FLERR, "Fix rbc/volume needs molecule IDs (one per cell): use an atom style with "
                      "molecules, e.g. atom_style molecular or full");
  angle_type = utils::inumeric(FLERR, arg[3], false, lmp);
  if (angle_type < 1 || angle_type > atom->nangletypes)
    error->all(FLERR, "Fix rbc/volume reads the cells' triangles as angles: angle type {} is not "
                      "between 1 and the number of angle types, {}", angle_type, atom->nangletypes);
  bool given = false;
  for (int iarg = 4; iarg < narg; iarg += 2) {
    if (iarg + 2 > narg) error->all(FLERR, "Fix rbc/volume: keyword {} needs a value", arg[iarg]);
    const double value = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
    if (strcmp(arg[iarg], "ka") == 0) coeff.ka = value;
    else if (strcmp(arg[iarg], "kv") == 0) coeff.kv = value;
    else if (strcmp(arg[iarg], "vratio") == 0) {
      coeff.vratio = value;
      continue;    // a target alone is no term: ka or kv must still be given
    } else error->all(FLERR, "Fix rbc/volume: unknown keyword {}; usage: {}", arg[iarg], usage);
    given = true;
  }
  if (!given) error->all(FLERR, "Fix rbc/volume: give ka and/or kv; usage: {}", usage);
  char message[MESSAGE_CAPACITY];
  if (rbc_fix_volume_check_coeff(&coeff, message, sizeof(message)) != RBC_OK)
    error->all(FLERR, message);

  scalar_flag = 1;
  extscalar = 1;
  array_flag = 1;
  size_array_rows = 0;
  size_array_rows_variable = 1;
  size_array_cols = NCOLUMNS;
  extarray = 0;
  global_freq = 1;
  energy_global_flag = 1;
  virial_global_flag = 1;
  // Per atom: each triangle's share of its cell's energy by area, and its r ⊗ f (see apply).
  energy_peratom_flag = 1;
  virial_peratom_flag = 1;
  comm_reverse = RbcPerAtom::COLUMNS;
  // A force-field term: its energy and virial count by default (fix_modify energy/virial no
  // turns them off), so that thermo pe, pressure and minimize see it.
  thermo_energy = 1;
  thermo_virial = 1;
  dynamic_group_allow = 0;
}

FixRBCVolume::~FixRBCVolume() = default;

int FixRBCVolume::setmask()
{
  // pre_reverse: forces on ghost atoms are added before LAMMPS's reverse communication sums
  // them into their owners (post_force would come too late for them).
  return PRE_REVERSE | MIN_PRE_REVERSE;
}

void FixRBCVolume::init()
{
  if (!force->angle)
    error->all(FLERR, "Fix rbc/volume reads the cells' triangles from the angle list: define an "
                      "angle style (e.g. angle_style rbc/area, or zero) for angle type {}", angle_type);
  int flag, cols, ghost;
  xref_index = atom->find_custom_ghost(XREF, flag, cols, ghost);
  if (xref_index < 0 || flag != 1 || cols != 3 || !ghost)
    error->all(FLERR,
               "Fix rbc/volume needs each atom's reference position for A0 and V0: define "
               "'fix ID all property/atom d2_{} 3 ghost yes' and read it from the data file",
               XREF);
  cells_ready = false;
}

RbcFixVolumeArgs FixRBCVolume::args(const double *x, const double *shift_rows, double *f)
{
  return RbcFixVolumeArgs{reinterpret_cast<const double(*)[3]>(x),
                          reinterpret_cast<const double(*)[3]>(shift_rows),
                          reinterpret_cast<double(*)[3]>(f),
                          atom->molecule,
                          atom->mask,
                          groupbit,
                          atom->nlocal,
                          atom->nlocal + atom->nghost,
                          force->newton_bond,
                          neighbor->nanglelist ? reinterpret_cast<const int(*)[4]>(neighbor->anglelist[0])
                                               : nullptr,
                          neighbor->nanglelist,
                          angle_type,
                          cell_of_molecule.data(),
                          static_cast<int>(cell_of_molecule.size()),
                          static_cast<int>(molecule_of_cell.size())};
}

RbcReport FixRBCVolume::report(char *buf, size_t capacity)
{
  return RbcReport{atom->tag, atom->nlocal + atom->nghost, update->ntimestep, buf, capacity};
}

/* The cells (molecule IDs that have triangles on some rank) and their reference A0, V0. Runs at
   the start of every run and minimization, when the angle list exists. */

void FixRBCVolume::setup_cells()
{
  char message[MESSAGE_CAPACITY];
  const RbcReport rep = report(message, sizeof(message));
  const int nall = atom->nlocal + atom->nghost;
  tagint maxmol_local = 0, maxmol = 0;
  for (int i = 0; i < nall; i++) maxmol_local = std::max(maxmol_local, atom->molecule[i]);
  MPI_Allreduce(&maxmol_local, &maxmol, 1, MPI_LMP_TAGINT, MPI_MAX, world);

  std::vector<int> marks(maxmol + 1, 0), all_marks(maxmol + 1, 0);
  cell_of_molecule.assign(maxmol + 1, -1);
  molecule_of_cell.clear();
  RbcFixVolumeArgs a = args(atom->x[0], nullptr, nullptr);
  if (rbc_fix_volume_mark_cells(&a, marks.data(), &rep) != RBC_OK) error->one(FLERR, message);
  MPI_Allreduce(marks.data(), all_marks.data(), maxmol + 1, MPI_INT, MPI_MAX, world);
  for (int m = 0; m <= maxmol; m++) {
    if (!all_marks[m]) continue;
    cell_of_molecule[m] = static_cast<int>(molecule_of_cell.size());
    molecule_of_cell.push_back(m);
  }
  const int ncells = static_cast<int>(molecule_of_cell.size());
  if (ncells == 0)
    error->all(FLERR, "Fix rbc/volume {}: no angles of type {} with all three atoms in group {}: "
                      "no cell to constrain", id, angle_type, group->names[igroup]);
  size_array_rows = ncells;
  local.assign(2 * ncells, 0.0);
  total.assign(2 * ncells, 0.0);
  reference.assign(2 * ncells, 0.0);
  energy.assign(2 * ncells, 0.0);
  slope.assign(2 * ncells, 0.0);

  a = args(atom->darray[xref_index][0], nullptr, nullptr);
  if (rbc_fix_volume_sums(&a, local.data(), &rep) != RBC_OK) error->one(FLERR, message);
  MPI_Allreduce(local.data(), reference.data(), 2 * ncells, MPI_DOUBLE, MPI_SUM, world);
  cells_ready = true;
}

void FixRBCVolume::setup_pre_reverse(int eflag, int vflag)
{
  setup_cells();
  apply(eflag, vflag);
}

void FixRBCVolume::pre_reverse(int eflag, int vflag)
{
  apply(eflag, vflag);
}

void FixRBCVolume::min_pre_reverse(int eflag, int vflag)
{
  apply(eflag, vflag);
}

/* One force evaluation: this rank's sums, one MPI_Allreduce, the cells' energies and slopes, the
   forces (on ghosts too with newton_bond on; the reverse communication that follows brings them
   home) and this rank's share of the virial. Per atom, when compute pe/atom or stress/atom asks:
   each vertex gets a third of its triangles' shares of the cell's energy (in proportion to their
   areas) and its own r ⊗ f of each triangle; ghost shares are sent to their owners here. */

void FixRBCVolume::apply(int eflag, int vflag)
{
  if (!cells_ready) setup_cells();
  ev_init(eflag, vflag);
  const bool per_atom = eflag_atom || vflag_atom;
  if (per_atom) peratom.prepare(atom->nmax, atom->nlocal + atom->nghost);
  char message[MESSAGE_CAPACITY];
  const RbcReport rep = report(message, sizeof(message));

  // Unwrapped position = x + shift: the image flags of owned atoms times the box vectors.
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

  const int ncells = static_cast<int>(molecule_of_cell.size());
  const RbcFixVolumeArgs a = args(atom->x[0], shift.data(), atom->f[0]);
  if (rbc_fix_volume_sums(&a, local.data(), &rep) != RBC_OK) error->one(FLERR, message);
  MPI_Allreduce(local.data(), total.data(), 2 * ncells, MPI_DOUBLE, MPI_SUM, world);
  if (rbc_fix_volume_cells(&coeff, ncells, total.data(), reference.data(), molecule_of_cell.data(),
                           energy.data(), slope.data(), message, sizeof(message)) != RBC_OK)
    error->all(FLERR, "{} (step {})", message, update->ntimestep);
  energy_total = 0.0;
  for (double e : energy) energy_total += e;

  double w[6];
  if (rbc_fix_volume_forces(&a, total.data(), energy.data(), slope.data(),
                            per_atom ? peratom.energy_rows() : nullptr,
                            per_atom ? peratom.virial_rows() : nullptr, w, &rep) != RBC_OK)
    error->one(FLERR, message);
  if (vflag_global)
    for (int k = 0; k < 6; k++) virial[k] += w[k];
  if (per_atom) {
    if (force->newton_bond) comm->reverse_comm(this);
    peratom.add_to(eflag_atom ? eatom : nullptr, vflag_atom ? vatom : nullptr, nlocal);
  }
}

int FixRBCVolume::pack_reverse_comm(int n, int first, double *buf)
{
  return peratom.pack(n, first, buf);
}

void FixRBCVolume::unpack_reverse_comm(int n, int *list, double *buf)
{
  peratom.unpack(n, list, buf);
}

/* The energy of all cells (the same on every rank). */

double FixRBCVolume::compute_scalar()
{
  return energy_total;
}

/* Row i = cell i (molecule IDs in increasing order): molecule ID, A, A0, V, V0 (of the reference
   shape, not scaled by vratio), energy, area energy, volume energy. */

double FixRBCVolume::compute_array(int i, int j)
{
  if (i < 0 || i >= static_cast<int>(molecule_of_cell.size())) return 0.0;
  switch (j) {
    case 0: return molecule_of_cell[i];
    case 1: return total[2 * i];
    case 2: return reference[2 * i];
    case 3: return total[2 * i + 1];
    case 4: return reference[2 * i + 1];
    case 5: return energy[2 * i] + energy[2 * i + 1];
    case 6: return energy[2 * i];
    case 7: return energy[2 * i + 1];
    default: return 0.0;
  }
}

double FixRBCVolume::memory_usage()
{
  return (double) (cell_of_molecule.size() + molecule_of_cell.size()) * sizeof(int) +
      (double) (reference.size() + local.size() + total.size() + energy.size() + slope.size() +
                shift.size()) * sizeof(double) + peratom.memory_usage();
}
