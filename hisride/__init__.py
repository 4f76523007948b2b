"""hisride: ride analysis of half-cars with hydraulically interconnected suspensions."""
from .io import load_vehicle, save_vehicle, typical
from .vehicle import frf, output_frf
