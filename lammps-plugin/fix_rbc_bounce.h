/* fix rbc/bounce: bounce-back of fluid atoms (the group) off the moving bilayer triangles (the
 * angles of one type), the reaction going to the triangles' vertices (one MPI_Allreduce per step),
 * with a periodic leak check by winding number. Thin glue: the collision
 * loop and the side test are Rust (src/lammps/fix_bounce.rs, src/engine/bounce.rs,
 * src/kernels/bounce.rs), the same code as the native engine.
 * Documentation: docs/styles/fix_rbc_bounce.md. */

#ifndef RBC_FIX_RBC_BOUNCE_H
#define RBC_FIX_RBC_BOUNCE_H

#include "fix.h"
#include "rbc_kernels.h"

#include <vector>

namespace LAMMPS_NS {

class FixRBCBounce : public Fix {
 public:
  FixRBCBounce(class LAMMPS *, int, char **);
  ~FixRBCBounce() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_neighbor() override;
  void initial_integrate(int) override;
  void post_integrate() override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;

 protected:
  int angle_type, inner_type, outer_type;
  int heldbit;                  // bilayer atoms of this group are held: no reaction
  bigint check_every;
  bool leak_error;
  RbcBounceSite *site;          // Rust state: all bilayer triangles and vertex positions
  bool stale;                   // atoms moved between ranks or were sorted since vertices were found
  std::vector<int> vertices;    // local indices of the owned bilayer atoms
  std::vector<double> reactions;    // impulse per bilayer vertex (3 each), summed over ranks
  bigint reflections_local;     // bounces of this rank's atoms since the fix was defined
  bigint leaked;                // fluid atoms on the wrong side at the latest check, all ranks

  void gather_triangles();
  double inverse_mass(int i) const;
  RbcBounceAtoms atoms_view();
  void find_vertices();
  void share_vertices(int after, int check);
  void check_leaks();
};

}    // namespace LAMMPS_NS

#endif
