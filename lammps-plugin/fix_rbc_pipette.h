/* fix rbc/pipette: the micropipette of the aspiration scene of the rbc model: a rigid tube with
 * a rounded mouth, a hard frictionless penalty contact on the group's atoms and the suction
 * pressure on the bilayer triangles (angles of one type) inside it. Thin glue: LAMMPS
 * bookkeeping and one MPI_Allreduce (the aspiration length) per step here, the physics in the
 * Rust kernels (src/lammps/fix_pipette.rs, src/kernels/pipette.rs).
 * Documentation: docs/styles/fix_rbc_pipette.md. */

#ifndef RBC_FIX_RBC_PIPETTE_H
#define RBC_FIX_RBC_PIPETTE_H

#include "fix.h"
#include "rbc_kernels.h"
#include "rbc_peratom.h"

#include <vector>

namespace LAMMPS_NS {

class FixRBCPipette : public Fix {
 public:
  FixRBCPipette(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup_pre_reverse(int, int) override;
  void pre_reverse(int, int) override;
  void min_pre_reverse(int, int) override;
  int modify_param(int, char **) override;
  double compute_scalar() override;
  double compute_vector(int) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

 protected:
  int angle_type;
  RbcPipetteCoeff coeff;
  double length;                         // aspiration length L (all ranks)
  double local[RBC_PIPETTE_TOTALS];      // this rank's energy, virial, force totals
  double total[RBC_PIPETTE_TOTALS];      // summed over ranks on demand
  bool reduced;
  std::vector<double> shift;             // per owned atom, 3 doubles: unwrapping lattice vector

  RbcPerAtom peratom;                    // shares of owned and ghost atoms, when asked for

  void apply(int eflag, int vflag);
  void check_coeff();
  void reduce();
};

}    // namespace LAMMPS_NS

#endif
