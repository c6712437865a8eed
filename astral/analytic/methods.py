"""The analytic methods' names, in one place (the scenario schema, the CLI choices and the
dispatcher read them from here)."""

#: first (section V, all e), linear (VI.b), second (VI.c, corrected), semi (second-order
#: averaging, all e: analytic/semi.py), semi3 (the same to third order: r O(eps^3), t O(eps^2))
METHODS = ("first", "linear", "second", "semi", "semi3")
SEMI_PSI = ("semi", "semi3")     # methods whose kernel carries psi (semi_psi); the others use outofplane.psi
