/* Registration of the plugin's styles with LAMMPS. The entry point lammpsplugin_init is Rust
 * (lammps-plugin/src/lib.rs: a cdylib exports only Rust symbols) and calls this. */

#include "rbc_lammpsplugin.h"

#include "bond_rbc_wlcpow.h"
#include "pair_rbc_dpd.h"
#include "fix_rbc_coupling.h"
#include "lammps.h"
#include "utils.h"

#include <cstring>

using namespace LAMMPS_NS;

namespace {
void *bond_rbc_wlcpow_creator(void *lmp)
{
  return new BondRBCWLCPow(static_cast<LAMMPS *>(lmp));
}

void *pair_rbc_dpd_creator(void *lmp)
{
  return new PairRBCDPD(static_cast<LAMMPS *>(lmp));
}

void *fix_rbc_coupling_creator(void *lmp, int argc, char **argv)
{
  return new FixRBCCoupling(static_cast<LAMMPS *>(lmp), argc, argv);
}
}    // namespace

// Each group of styles registers itself (defined below).
void rbc_lammps_register_membrane_styles(void *lmp, void *handle, lammpsplugin_regfunc reg);
void rbc_lammps_register_bounce_styles(void *lmp, void *handle, lammpsplugin_regfunc reg);

extern "C" void rbc_lammps_register_styles(void *lmp, void *handle, void *regfunc)
{
  auto *lammps = static_cast<LAMMPS *>(lmp);
  if (strcmp(lammps->version, RBC_LAMMPS_VERSION) != 0) {
    utils::logmesg(lammps,
                   "rbc plugin: built against the headers of LAMMPS {} but loaded into LAMMPS {}; "
                   "its styles are NOT registered (a C++ ABI mismatch would crash)\n",
                   RBC_LAMMPS_VERSION, lammps->version);
    return;
  }
  auto reg = reinterpret_cast<lammpsplugin_regfunc>(regfunc);
  lammpsplugin_t plugin;
  plugin.version = RBC_LAMMPS_VERSION;
  plugin.style = "bond";
  plugin.name = "rbc/wlcpow";
  plugin.info = "rbc/wlcpow: WLC+POW cytoskeleton spring of the two-component RBC model";
  plugin.author = "rbc-lammps";
  plugin.creator.v1 = &bond_rbc_wlcpow_creator;
  plugin.handle = handle;
  (*reg)(&plugin, lmp);

  plugin.style = "pair";
  plugin.name = "rbc/dpd";
  plugin.info = "rbc/dpd: DPD pair force with counter-based noise (same noise as the native engine)";
  plugin.creator.v1 = &pair_rbc_dpd_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "rbc/coupling";
  plugin.info = "rbc/coupling: bilayer-cytoskeleton coupling (elastic with breaking, damping, friction, noise)";
  plugin.creator.v2 = &fix_rbc_coupling_creator;
  (*reg)(&plugin, lmp);

  rbc_lammps_register_membrane_styles(lmp, handle, reg);
  rbc_lammps_register_bounce_styles(lmp, handle, reg);
}

/* ---- Membrane styles: dihedral rbc/bending, angle rbc/area, fix rbc/volume, bond rbc/visc ---- */

#include "angle_rbc_area.h"
#include "bond_rbc_visc.h"
#include "dihedral_rbc_bending.h"
#include "fix_rbc_volume.h"

namespace {
void *dihedral_rbc_bending_creator(void *lmp)
{
  return new DihedralRBCBending(static_cast<LAMMPS *>(lmp));
}
void *angle_rbc_area_creator(void *lmp)
{
  return new AngleRBCArea(static_cast<LAMMPS *>(lmp));
}
void *bond_rbc_visc_creator(void *lmp)
{
  return new BondRBCVisc(static_cast<LAMMPS *>(lmp));
}
void *fix_rbc_volume_creator(void *lmp, int argc, char **argv)
{
  return new FixRBCVolume(static_cast<LAMMPS *>(lmp), argc, argv);
}
}    // namespace

#include "fix_rbc_pipette.h"

namespace {
void *fix_rbc_pipette_creator(void *lmp, int argc, char **argv)
{
  return new FixRBCPipette(static_cast<LAMMPS *>(lmp), argc, argv);
}
}    // namespace

/* Called by rbc_lammps_register_styles after its version check. */
void rbc_lammps_register_membrane_styles(void *lmp, void *handle, lammpsplugin_regfunc reg)
{
  lammpsplugin_t plugin;
  plugin.version = RBC_LAMMPS_VERSION;
  plugin.author = "rbc-lammps";
  plugin.handle = handle;

  plugin.style = "dihedral";
  plugin.name = "rbc/bending";
  plugin.info = "rbc/bending: bilayer bending kb[1 - cos(theta - theta0)] of the two-component RBC model";
  plugin.creator.v1 = &dihedral_rbc_bending_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "angle";
  plugin.name = "rbc/area";
  plugin.info = "rbc/area: local triangle area kl(A - A0)^2/(2 A0) and C/A repulsion of the RBC model";
  plugin.creator.v1 = &angle_rbc_area_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "bond";
  plugin.name = "rbc/visc";
  plugin.info = "rbc/visc: membrane viscosity (dissipative + random) of the RBC model";
  plugin.creator.v1 = &bond_rbc_visc_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "rbc/volume";
  plugin.info = "rbc/volume: global area and volume of each RBC (molecule)";
  plugin.creator.v2 = &fix_rbc_volume_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "rbc/pipette";
  plugin.info = "rbc/pipette: micropipette contact and suction on the RBC bilayer";
  plugin.creator.v2 = &fix_rbc_pipette_creator;
  (*reg)(&plugin, lmp);
}

/* ---- Bounce-back boundaries: fix rbc/wall, fix rbc/bounce ---- */

#include "fix_rbc_bounce.h"
#include "fix_rbc_wall.h"

namespace {
void *fix_rbc_wall_creator(void *lmp, int argc, char **argv)
{
  return new FixRBCWall(static_cast<LAMMPS *>(lmp), argc, argv);
}
void *fix_rbc_bounce_creator(void *lmp, int argc, char **argv)
{
  return new FixRBCBounce(static_cast<LAMMPS *>(lmp), argc, argv);
}
}    // namespace

/* Called by rbc_lammps_register_styles after its version check. */
void rbc_lammps_register_bounce_styles(void *lmp, void *handle, lammpsplugin_regfunc reg)
{
  lammpsplugin_t plugin;
  plugin.version = RBC_LAMMPS_VERSION;
  plugin.author = "rbc-lammps";
  plugin.handle = handle;
  plugin.style = "fix";
  plugin.name = "rbc/wall";
  plugin.info = "rbc/wall: no-slip bounce-back off two sliding planar walls (native engine rule)";
  plugin.creator.v2 = &fix_rbc_wall_creator;
  (*reg)(&plugin, lmp);
  plugin.name = "rbc/bounce";
  plugin.info = "rbc/bounce: bounce-back of fluid off moving bilayer triangles, leak check";
  plugin.creator.v2 = &fix_rbc_bounce_creator;
  (*reg)(&plugin, lmp);
}
