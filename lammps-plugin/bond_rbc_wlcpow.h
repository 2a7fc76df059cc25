/* bond_style rbc/wlcpow: the WLC+POW cytoskeleton spring of the rbc model (or the WLC spring
 * alone, `bond_coeff N kBT p x0 none`, for the prestressed network).
 * Thin glue: LAMMPS bookkeeping here, the force law in the Rust kernel (src/lammps/bond_wlcpow.rs,
 * src/kernels/spring.rs). Documentation: docs/styles/bond_rbc_wlcpow.md. */

#ifndef RBC_BOND_RBC_WLCPOW_H
#define RBC_BOND_RBC_WLCPOW_H

#include "bond.h"
#include "rbc_kernels.h"

namespace LAMMPS_NS {

class BondRBCWLCPow : public Bond {
 public:
  BondRBCWLCPow(class LAMMPS *);
  ~BondRBCWLCPow() override;
  void compute(int, int) override;
  void coeff(int, char **) override;
  void init_style() override;
  double equilibrium_distance(int) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_data(FILE *) override;
  double single(int, double, int, int, double &) override;
  double memory_usage() override;

 protected:
  RbcWlcPowCoeff *coeffs;    // per bond type, [0] unused
  int xref_index;            // index of rbc_xref in atom->darray, -1 until found
  int maxbond;               // allocated length of ebond, fbond
  double *ebond, *fbond;     // per-bond energy and force for ev_tally

  void allocate();
  double **xref();
  RbcReport report(char *buf, size_t capacity);
};

}    // namespace LAMMPS_NS

#endif
