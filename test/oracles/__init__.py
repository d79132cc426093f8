"""
References the tests compare the package with; the package never imports them.

Each is an independent route to one of the package's answers (the paper's
closed forms, the relay's peaks in closed form, the half-path construction
of T_v, a linear-program transcription, the full model's CasADi/IPOPT
transcription and Pinocchio/DOP853 integrator, ...), or a formula the package no
longer needs but the tests check it against.
"""
