/* fix rbc/bounce: bounce-back of fluid atoms (the group) off the moving bilayer triangles (the
 * angles of one type), the reaction going to the triangles' vertices, with a periodic leak check
 * by winding number. Rank-local: triangles from owned and ghost atoms, the bilayer's new
 * positions forward-communicated after the drift, the reactions on ghosts reverse-communicated
 * to their owners. Thin glue: the collision loop and the side test are Rust
 * (src/lammps/fix_bounce.rs, src/kernels/bounce.rs, src/engine/bounce.rs), the same rule as the
 * native engine.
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
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

 protected:
  int angle_type, inner_type, outer_type;
  int heldbit;                  // bilayer atoms of this group are held: no reaction
  bigint check_every;
  bool leak_error;
  RbcBounceSite *site;          // Rust state: the triangles, this rank's instances of them
  bool stale;                   // atoms moved between ranks or were sorted since the rebuild
  double ghost_cutoff;          // comm->get_comm_cutoff() of this run
  std::vector<int> is_vertex;   // per local atom (owned and ghost): a bilayer vertex?
  std::vector<double> inverse;  // per local atom: inverse mass, 0 for held atoms
  std::vector<double> reactions;    // per local atom: reaction impulse (3 each)
  enum { INVERSE_MASSES, POSITIONS } forwarding;    // what pack_forward_comm sends
  bigint forced_rebuilds;       // neighbor-list builds this fix forced to keep its ghosts
  bigint reflections_local;     // bounces of this rank's atoms since the fix was defined
  bigint leaked;                // fluid atoms on the wrong side at the latest check, all ranks

  void gather_triangles();
  double inverse_mass(int i) const;
  RbcBounceAtoms atoms_view();
  void rebuild();
  void check_reach(const RbcBounceReach &mine);
  void share_vertices(int check);
  void check_leaks();
};

}    // namespace LAMMPS_NS

#endif
