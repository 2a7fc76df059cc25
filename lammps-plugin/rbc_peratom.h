/* Per-atom energy and virial of the plugin's fixes, for compute pe/atom and compute stress/atom.
 *
 * LAMMPS reads a fix's eatom/vatom for its owned atoms only, so a fix whose elements give shares
 * to ghost atoms must send those to their owners itself. The Rust side accumulates into the
 * buffers here (owned then ghost rows, 7 doubles per atom: energy, then xx yy zz xy xz yz); the
 * fix reverse-communicates them with pack()/unpack() when ghosts received shares and then adds
 * the owned rows to its eatom/vatom (allocated and zeroed by Fix::ev_init). */

#ifndef RBC_PERATOM_H
#define RBC_PERATOM_H

#include "memory.h"

#include <cstring>

namespace LAMMPS_NS {

class RbcPerAtom {
 public:
  static constexpr int COLUMNS = 7;

  explicit RbcPerAtom(Memory *memory) : memory(memory), nmax(0), energy(nullptr), virial(nullptr) {}
  ~RbcPerAtom()
  {
    memory->destroy(energy);
    memory->destroy(virial);
  }
  RbcPerAtom(const RbcPerAtom &) = delete;
  RbcPerAtom &operator=(const RbcPerAtom &) = delete;

  /* Zeroed rows for nall atoms, grown to LAMMPS's per-atom capacity amax when needed. */
  void prepare(int amax, int nall)
  {
    if (amax > nmax) {
      memory->destroy(energy);
      memory->destroy(virial);
      nmax = amax;
      memory->create(energy, nmax, "rbc:peratom:energy");
      memory->create(virial, nmax, 6, "rbc:peratom:virial");
    }
    if (nall > 0) {
      std::memset(energy, 0, sizeof(double) * nall);
      std::memset(&virial[0][0], 0, sizeof(double) * 6 * nall);
    }
  }

  double *energy_rows() { return energy; }
  double (*virial_rows())[6] { return nmax > 0 ? reinterpret_cast<double(*)[6]>(virial[0]) : nullptr; }

  int pack(int n, int first, double *buf) const
  {
    int m = 0;
    for (int i = first; i < first + n; i++) {
      buf[m++] = energy[i];
      for (int k = 0; k < 6; k++) buf[m++] = virial[i][k];
    }
    return m;
  }

  void unpack(int n, const int *list, const double *buf)
  {
    int m = 0;
    for (int i = 0; i < n; i++) {
      const int j = list[i];
      energy[j] += buf[m++];
      for (int k = 0; k < 6; k++) virial[j][k] += buf[m++];
    }
  }

  /* Adds the owned rows to a fix's eatom and vatom: pass those ev_init set up (eflag_atom,
     vflag_atom), null for the others. */
  void add_to(double *eatom, double **vatom, int nlocal) const
  {
    if (eatom)
      for (int i = 0; i < nlocal; i++) eatom[i] += energy[i];
    if (vatom)
      for (int i = 0; i < nlocal; i++)
        for (int k = 0; k < 6; k++) vatom[i][k] += virial[i][k];
  }

  double memory_usage() const { return 7.0 * nmax * sizeof(double); }

 private:
  Memory *memory;
  int nmax;
  double *energy;
  double **virial;
};

}    // namespace LAMMPS_NS

#endif
