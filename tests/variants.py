"""Vehicle variants shared by the tests."""
import dataclasses

import hisride


def long_thin(car):
    """The canonical car with both pipes of each circuit 2.5 m long, 10 mm bore."""
    hyd = car.hydraulics.map_elements(
        lambda e: dataclasses.replace(e, length=2.5, diameter=0.010)
        if isinstance(e, hisride.Pipe) else e)
    return dataclasses.replace(car, name="long-thin", hydraulics=hyd)


def asymmetric(car):
    """An asymmetric variant: heavier left wheel, stiffer right tyre and spring,
    bigger right cylinder, a longer pipe in circuit A."""
    h = car.hydraulics
    a = h.circuits[0]
    els = list(a.elements)
    els[1] = dataclasses.replace(els[1], length=1.7)
    circuits = (dataclasses.replace(a, elements=tuple(els)), h.circuits[1])
    hyd = dataclasses.replace(h, cylinder_right=dataclasses.replace(h.cylinder_right, bore=0.055),
                              circuits=circuits)
    return dataclasses.replace(
        car, name="asymmetric",
        left=dataclasses.replace(car.left, unsprung_mass=52.0),
        right=dataclasses.replace(car.right, tyre_stiffness=170e3, spring_stiffness=19e3),
        hydraulics=hyd)


def two_accumulators(car):
    """Another arrangement, as data: an accumulator at each end of every circuit,
    one reached through a short pipe, and a single 2 m line between them:
    chamber | Rc | (Ra + pipe + acc) | pipe | (Ra + acc) | Rc | chamber."""
    h = car.hydraulics
    acc = hisride.Accumulator(0.4e-3, 1.5e6, 1.4)
    near = hisride.Branch(acc, (hisride.Valve(1.2e8), hisride.Pipe(0.3, 0.012)))
    far = hisride.Branch(acc, (hisride.Valve(1.2e8),))
    elements = (hisride.Valve(1.5e8), near, hisride.Pipe(2.0, 0.02), far, hisride.Valve(1.5e8))
    circuits = tuple(dataclasses.replace(c, elements=elements) for c in h.circuits)
    return dataclasses.replace(car, name="two-accumulators",
                               hydraulics=dataclasses.replace(h, circuits=circuits))


def redesigned(car, gas_volume, rc, ra):
    """``car`` with every accumulator's gas volume and every valve replaced
    (cylinder valves ``rc``, accumulator valves ``ra``) [m^3, Pa s/m^3]."""
    def element(e):
        if isinstance(e, hisride.Valve):
            return hisride.Valve(rc)
        if isinstance(e, hisride.Branch):
            tail = tuple(hisride.Valve(ra) if isinstance(x, hisride.Valve) else x
                         for x in e.elements)
            return hisride.Branch(dataclasses.replace(e.accumulator, gas_volume=gas_volume), tail)
        return e
    return dataclasses.replace(car, hydraulics=car.hydraulics.map_elements(element))
