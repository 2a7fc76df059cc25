/* The bilayer triangles of the membrane fixes, gathered on every rank (shared by fix rbc/bounce
 * and fix rbc/coupling, which both need the whole surface wherever their atoms are). */

#ifndef RBC_TRIANGLES_H
#define RBC_TRIANGLES_H

#include "lammps.h"
#include "lmptype.h"

#include <vector>

/* The atom-ID triples of every angle of `angle_type`, each once (from the atom that stores it
   as its central atom, which holds it with newton_bond on or off), on every rank; `style` names
   the fix in the errors (no such angle, too many). */
std::vector<LAMMPS_NS::tagint> rbc_gather_triangles(LAMMPS_NS::LAMMPS *lmp, int angle_type,
                                                    const char *style);

#endif
