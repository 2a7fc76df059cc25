/* fix rbc/coupling: the bilayer-cytoskeleton coupling of the rbc model (elastic connection with
 * breaking, damping, friction and noise). Thin glue: LAMMPS bookkeeping and communication here,
 * the search and the forces in Rust (src/lammps/fix_coupling.rs, src/kernels/coupling/).
 * Documentation: docs/styles/fix_rbc_coupling.md. */

#ifndef RBC_FIX_RBC_COUPLING_H
#define RBC_FIX_RBC_COUPLING_H

#include "fix.h"
#include "rbc_kernels.h"
#include "rbc_peratom.h"

namespace LAMMPS_NS {

class FixRBCCoupling : public Fix {
 public:
  FixRBCCoupling(class LAMMPS *, int, char **);
  ~FixRBCCoupling() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void min_setup(int) override;
  void post_neighbor() override;
  void min_post_neighbor() override;
  void setup_pre_reverse(int, int) override;
  void pre_reverse(int, int) override;
  void min_pre_reverse(int, int) override;
  void post_force(int) override;
  void min_post_force(int) override;
  double compute_scalar() override;
  double compute_vector(int) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  double memory_usage() override;

 protected:
  int angle_type;              // the angles of this type are the bilayer triangles
  RbcCouplingParams params;
  RbcCouplingSite *site;       // Rust state: all bilayer triangles, this rank's images of them
  bool stale;                  // atoms moved between ranks or were sorted since the last build
  int nmax;                    // allocated rows of fbuf
  double **fbuf;               // coupling forces on owned and ghost atoms, reverse-communicated
  double energy_local;         // elastic energy of this rank's connections, last compute
  int partner_index, centre_index, broken_index;    // atom->ivector of fix property/atom
  int eflag_caller;            // the step's eflag, seen in pre_reverse (post_force gets none)
  RbcPerAtom peratom;          // per-atom shares of owned and ghost atoms, when asked for
  bool sending_peratom;        // which buffer the reverse communication carries

  void gather_triangles();
  void couple(int vflag, int thermostat);
  RbcCouplingAtoms atoms_view();
  bigint count_connections(bool broken_only);
};

}    // namespace LAMMPS_NS

#endif
