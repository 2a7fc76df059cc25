/* fix rbc/wall: bounce-back of the group's atoms off two planar no-slip walls normal to one
 * non-periodic axis, each sliding with its own velocity. Thin glue: the rule is Rust
 * (src/lammps/fix_wall.rs, src/kernels/bounce.rs), the same code as the native engine.
 * Documentation: docs/styles/fix_rbc_wall.md. */

#ifndef RBC_FIX_RBC_WALL_H
#define RBC_FIX_RBC_WALL_H

#include "fix.h"
#include "rbc_kernels.h"

namespace LAMMPS_NS {

class FixRBCWall : public Fix {
 public:
  FixRBCWall(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void post_integrate() override;
  double compute_scalar() override;
  void write_restart(FILE *) override;
  void restart(char *) override;

 protected:
  RbcWallParams params;
  bigint bounces_local;    // bounces of this rank's atoms since the fix was defined

  void read_box();
};

}    // namespace LAMMPS_NS

#endif
