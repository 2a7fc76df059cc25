/* fix rbc/volume: the global area and volume terms of each cell (molecule ID) of the rbc model,
 * ka (A - A0)^2 / (2 A0) + kv (V - V0)^2 / (2 V0), over the triangles given as angles of one type.
 * Thin glue: LAMMPS bookkeeping and the one MPI_Allreduce per step here, the physics in the Rust
 * kernels (src/lammps/fix_volume.rs, src/kernels/{area,volume}.rs).
 * Documentation: docs/styles/fix_rbc_volume.md. */

#ifndef RBC_FIX_RBC_VOLUME_H
#define RBC_FIX_RBC_VOLUME_H

#include "fix.h"
#include "rbc_kernels.h"
#include "rbc_peratom.h"

#include <vector>

namespace LAMMPS_NS {

class FixRBCVolume : public Fix {
 public:
  FixRBCVolume(class LAMMPS *, int, char **);
  ~FixRBCVolume() override;
  int setmask() override;
  void init() override;
  void setup_pre_reverse(int, int) override;
  void pre_reverse(int, int) override;
  void min_pre_reverse(int, int) override;
  double compute_scalar() override;
  double compute_array(int, int) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  double memory_usage() override;

 protected:
  int angle_type;
  RbcVolumeCoeff coeff;
  int xref_index;                      // index of rbc_xref in atom->darray
  bool cells_ready;                    // cells and references set up for this run
  std::vector<int> cell_of_molecule;   // molecule ID -> cell number, -1 if not a cell
  std::vector<int> molecule_of_cell;
  std::vector<double> reference;       // per cell A0, V0
  std::vector<double> local, total;    // per cell A, V: this rank's share, all ranks' sum
  std::vector<double> energy, slope;   // per cell [U_area, U_volume], [dU/dA, dU/dV]
  double energy_total;
  std::vector<double> shift;           // per owned atom, 3 doubles: unwrapping lattice vector
  RbcPerAtom peratom;                  // shares of owned and ghost atoms, when asked for

  void setup_cells();
  void apply(int eflag, int vflag);
  RbcFixVolumeArgs args(const double *x, const double *shift_rows, double *f);
  RbcReport report(char *buf, size_t capacity);
};

}    // namespace LAMMPS_NS

#endif
