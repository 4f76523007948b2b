"""Hydraulic circuits: element transfer matrices, exact network admittance
(:mod:`.elements`, :mod:`.network`) and the rational LTI block (:mod:`.rational`)."""
