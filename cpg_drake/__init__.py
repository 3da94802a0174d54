"""cpg-drake: the Fourier + RNN central pattern generator of Tran et al.
(IROS 2009) and its reflex-based quadruped controller, on Drake."""

__version__ = "0.1.0"
