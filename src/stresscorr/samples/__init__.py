"""Sample preparation (lattices, packings) and LAMMPS simulation."""
