"""C2G-Synth's grasp synthesiser: initialisation, energies, the annealed optimiser with close-until-contact, the
physics filter, the sharded production run, and re-judging stored grasps with the robust simulation test."""
