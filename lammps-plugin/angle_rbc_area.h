/* angle_style rbc/area: one "angle" per triangle (atoms in outward order) with the local area
 * term kl (A - A0)^2 / (2 A0) of the bilayer and the C/A repulsion of the prestressed cytoskeleton
 * (C per type, or per triangle from its reference shape: angle_coeff N kl prestress f T).
 * Thin glue: LAMMPS bookkeeping here, the physics in the Rust kernels (src/lammps/angle_area.rs,
 * src/kernels/{area,repulsion}.rs). Documentation: docs/styles/angle_rbc_area.md. */

#ifndef RBC_ANGLE_RBC_AREA_H
#define RBC_ANGLE_RBC_AREA_H

#include "angle.h"
#include "rbc_kernels.h"

namespace LAMMPS_NS {

class AngleRBCArea : public Angle {
 public:
  AngleRBCArea(class LAMMPS *);
  ~AngleRBCArea() override;
  void compute(int, int) override;
  void coeff(int, char **) override;
  void init_style() override;
  double equilibrium_angle(int) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_data(FILE *) override;
  double single(int, int, int, int) override;
  double memory_usage() override;

 protected:
  RbcAreaCoeff *coeffs;    // per angle type, [0] unused
  int xref_index;          // index of rbc_xref in atom->darray, -1 until found
  int maxangle;            // allocated rows of eangle, fangle
  double *eangle;          // per-angle energy for ev_tally
  double (*fangle)[6];     // per-angle forces on atoms 1 and 3 for ev_tally

  void allocate();
};

}    // namespace LAMMPS_NS

#endif
