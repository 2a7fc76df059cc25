#include "rbc_triangles.h"

#include "atom.h"
#include "comm.h"
#include "error.h"

using namespace LAMMPS_NS;

std::vector<tagint> rbc_gather_triangles(LAMMPS *lmp, int angle_type, const char *style)
{
  Atom *atom = lmp->atom;
  std::vector<tagint> mine;
  for (int i = 0; i < atom->nlocal; i++)
    for (int m = 0; m < atom->num_angle[i]; m++)
      if (atom->angle_type[i][m] == angle_type && atom->angle_atom2[i][m] == atom->tag[i]) {
        mine.push_back(atom->angle_atom1[i][m]);
        mine.push_back(atom->angle_atom2[i][m]);
        mine.push_back(atom->angle_atom3[i][m]);
      }
  const int n = static_cast<int>(mine.size());
  const int nprocs = lmp->comm->nprocs;
  std::vector<int> counts(nprocs), displs(nprocs);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, lmp->world);
  bigint total = 0;
  for (int p = 0; p < nprocs; p++) {
    displs[p] = static_cast<int>(total);
    total += counts[p];
  }
  if (total == 0)
    lmp->error->all(FLERR, "Fix {}: no angles of type {}, so no bilayer triangles", style, angle_type);
  if (total > MAXSMALLINT) lmp->error->all(FLERR, "Fix {}: too many bilayer triangles", style);
  std::vector<tagint> all(total);
  MPI_Allgatherv(mine.data(), n, MPI_LMP_TAGINT, all.data(), counts.data(), displs.data(),
                 MPI_LMP_TAGINT, lmp->world);
  return all;
}
