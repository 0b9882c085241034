"""Build the mass-case-independent parts of the model from an :class:`~.config.AircraftFem`.

Components are beam polylines through stations; consecutive stations are split into
elements whose properties are interpolated linearly at the element midpoint. Nodes of
different components that coincide (1 mm) are merged, which is how the centre body,
spine and wings connect. Lifting components get one streamwise strip per element; the
elevator covers the strips of its component inside its spanwise range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dzvload.aero import config as cfgmod
from dzvload.aero.beam import BeamElement, BeamModel, ModalModel, PointMass
from dzvload.aero.strip import Strips, spline_rows
from dzvload.errors import InputError, ModelError
from dzvload.models.atmosphere import FlightCondition, flight_condition_at_temperature
from dzvload.models.datcom import datcom_lift_slope

_MERGE_TOL = 1e-3


def flight_condition(f: cfgmod.Flight) -> FlightCondition:
    """The flight condition of the description (its Mach number, dynamic pressure and temperature)."""
    return flight_condition_at_temperature(f.mach, f.dynamic_pressure, f.temperature)


@dataclass
class Aircraft:
    """Beam model, strips and bookkeeping shared by all mass cases."""

    config: cfgmod.AircraftFem
    beam: BeamModel
    strips: Strips
    flight: FlightCondition
    gravity: float                # [m/s^2]
    b_ref: float
    station_nodes: dict[str, list[int]]
    component_elements: dict[str, list[int]]
    sensor_nodes: dict[str, int]
    cut_node: int
    cut_elements: list[int]       # elements outboard of the cut (first one touches the cut node)
    outboard_nodes: np.ndarray    # nodes strictly outboard of the cut
    fuel_tanks: dict[str, float]  # full-tank mass per tank [kg]
    reference_area: float         # half-model lifting area [m^2]
    aspect_ratio: float
    cl_alpha: dict[str, float]

    @property
    def n_dof(self) -> int:
        return self.beam.n_dof


def _interp(sa, sb, t, name):
    va, vb = getattr(sa, name), getattr(sb, name)
    return (1 - t) * va + t * vb


def build_aircraft(cfg: cfgmod.AircraftFem) -> Aircraft:
    """Nodes, elements, lumped masses, strips, sensors and cut of the half model."""
    nodes: list[np.ndarray] = []

    def node_at(p) -> int:
        p = np.asarray(p, float)
        for i, q in enumerate(nodes):
            if np.linalg.norm(p - q) < _MERGE_TOL:
                return i
        nodes.append(p)
        return len(nodes) - 1

    elements: list[BeamElement] = []
    station_nodes: dict[str, list[int]] = {}
    comp_elems: dict[str, list[int]] = {}
    strip_data = []
    xhat = np.array([1.0, 0.0, 0.0])
    for ic, comp in enumerate(cfg.components):
        st = comp.stations
        station_nodes[comp.name] = []
        comp_elems[comp.name] = []
        for iseg, nel in enumerate(comp.elements):
            sa, sb = st[iseg], st[iseg + 1]
            pa, pb = np.array(sa.axis), np.array(sb.axis)
            ids = [node_at(pa + (pb - pa) * j / nel) for j in range(nel + 1)]
            if iseg == 0:
                station_nodes[comp.name].append(ids[0])
            station_nodes[comp.name].append(ids[-1])
            for j in range(nel):
                t = (j + 0.5) / nel
                p1, p2 = nodes[ids[j]], nodes[ids[j + 1]]
                e1 = (p2 - p1) / np.linalg.norm(p2 - p1)
                if comp.lifting is not None:
                    up = np.cross(xhat, e1)
                    if np.linalg.norm(up) < 1e-6:
                        raise InputError(f"components[{ic}].stations", comp.name, "a lifting component must not run streamwise")
                    up = up / np.linalg.norm(up)
                    if up[2] < 0:
                        up = -up
                else:
                    up = np.array(comp.up, float)
                e3 = up - np.dot(up, e1) * e1
                e3 /= np.linalg.norm(e3)
                e2 = np.cross(e3, e1)
                cg = _interp(sa, sb, t, "cg_aft") * xhat
                it = _interp(sa, sb, t, "i_torsion")
                elements.append(BeamElement(
                    (ids[j], ids[j + 1]), up, ea=_interp(sa, sb, t, "ea"), gj=_interp(sa, sb, t, "gj"),
                    ei2=_interp(sa, sb, t, "ei_out"), ei3=_interp(sa, sb, t, "ei_in"),
                    mass=_interp(sa, sb, t, "mass"), cg=(float(e2 @ cg), float(e3 @ cg)),
                    inertia=(it, 0.0, it), component=comp.name))
                comp_elems[comp.name].append(len(elements) - 1)
                if comp.lifting is not None:
                    strip_data.append((comp, len(elements) - 1, sa, sb, t, up, e1))
    xyz = np.array(nodes)

    # fuel tanks: distributed over the elements of the component with midpoint in y_range
    fuel_full = {}
    for it_, tank in enumerate(cfg.fuel_tanks):
        sel = []
        for ie in comp_elems[tank.component]:
            e = elements[ie]
            ymid = 0.5 * (xyz[e.nodes[0], 1] + xyz[e.nodes[1], 1])
            if tank.y_range[0] <= ymid <= tank.y_range[1]:
                sel.append(ie)
        if not sel:
            raise InputError(f"fuel_tanks[{it_}].y_range", list(tank.y_range), f"no element of {tank.component} inside")
        length = sum(np.linalg.norm(xyz[elements[i].nodes[1]] - xyz[elements[i].nodes[0]]) for i in sel)
        for ie in sel:
            e = elements[ie]
            e1 = (xyz[e.nodes[1]] - xyz[e.nodes[0]]) / np.linalg.norm(xyz[e.nodes[1]] - xyz[e.nodes[0]])
            e3 = e.up - np.dot(e.up, e1) * e1
            e3 /= np.linalg.norm(e3)
            e2 = np.cross(e3, e1)
            cg = tank.cg_aft * xhat
            e.fuel_mass += tank.mass / length
            e.fuel_cg = (float(e2 @ cg), float(e3 @ cg))
            e.fuel_inertia = (tank.i_torsion, 0.0, tank.i_torsion)
        fuel_full[tank.name] = tank.mass

    # lumped masses: nearest node (optionally of one component)
    pms = []
    for ip, pm in enumerate(cfg.point_masses):
        cand = range(len(xyz)) if pm.component is None else sorted(
            {n for ie in comp_elems.get(pm.component, []) for n in elements[ie].nodes})
        cand = list(cand)
        if not cand:
            raise InputError(f"point_masses[{ip}].component", pm.component, "unknown component")
        d = [np.linalg.norm(xyz[n] - np.array(pm.at)) for n in cand]
        nd = cand[int(np.argmin(d))]
        pms.append(PointMass(nd, pm.mass, tuple(np.array(pm.at) - xyz[nd]), pm.inertia, pm.name))

    sym = tuple(i for i, p in enumerate(xyz) if abs(p[1]) < _MERGE_TOL)
    beam = BeamModel(xyz, elements, pms, sym)

    # strips
    fl = flight_condition(cfg.flight)
    b_ref = 0.5 * cfg.reference.chord
    area = []
    for _comp, ie, sa, sb, t, _up, _e1 in strip_data:
        chord = _interp(sa, sb, t, "chord")
        n1, n2 = elements[ie].nodes
        dy = xyz[n2] - xyz[n1]
        area.append(chord * np.hypot(dy[1], dy[2]))
    s_half = float(np.sum(area))
    semispan = max(abs(p[1]) for p in xyz[[n for c in cfg.components if c.lifting for ie in comp_elems[c.name]
                                           for n in elements[ie].nodes]])
    ar = (2 * semispan) ** 2 / (2 * s_half)
    # area-weighted half-chord sweep of the lifting strips
    sweeps, weights = [], []
    for (comp, ie, sa, sb, _t, _up, _e1), a in zip(strip_data, area):
        f = comp.lifting.axis_chord_fraction
        n1, n2 = elements[ie].nodes
        x1 = xyz[n1, 0] + (0.5 - f) * _chord_at(sa, sb, xyz, n1)
        x2 = xyz[n2, 0] + (0.5 - f) * _chord_at(sa, sb, xyz, n2)
        sweeps.append(np.arctan2(x2 - x1, np.hypot(*(xyz[n2, 1:] - xyz[n1, 1:]))))
        weights.append(a)
    sweep_half = float(np.average(sweeps, weights=weights))
    cla_auto = datcom_lift_slope(ar, fl.mach, float(np.tan(sweep_half)))
    cl_alpha = {c.name: (cla_auto if c.lifting.cl_alpha == "auto" else float(c.lifting.cl_alpha))
                for c in cfg.components if c.lifting is not None}

    elev = cfg.controls["elevator"]
    rows = []
    for (comp, ie, sa, sb, t, up, _e1) in strip_data:
        n1, n2 = elements[ie].nodes
        p = 0.5 * (xyz[n1] + xyz[n2])
        chord = _interp(sa, sb, t, "chord")
        f = comp.lifting.axis_chord_fraction
        b = 0.5 * chord
        a = 2.0 * (f - 0.5)
        span_axis = np.cross(up, xhat)
        span_axis /= np.linalg.norm(span_axis)
        width = float(np.hypot(*(xyz[n2, 1:] - xyz[n1, 1:])))
        hinge, frac = np.nan, 0.0
        if comp.name == elev.component:
            y1, y2 = sorted((xyz[n1, 1], xyz[n2, 1]))
            ov = max(0.0, min(y2, elev.y_range[1]) - max(y1, elev.y_range[0]))
            if ov > 0:
                hinge, frac = 1.0 - 2.0 * elev.chord_fraction, ov / (y2 - y1)
        rows.append(dict(point=p, normal=up, span_axis=span_axis, b=b, a=a, width=width,
                         cl_scale=cl_alpha[comp.name] / (2 * np.pi), hinge=hinge, frac=frac,
                         kin=spline_rows(p, up, span_axis, xyz, [n1, n2], [0.5, 0.5], beam.n_dof),
                         inc=np.deg2rad(_interp(sa, sb, t, "incidence_deg")), surface=comp.name))
    if not any(r["frac"] > 0 for r in rows):
        raise InputError("controls.elevator.y_range", list(elev.y_range), "covers no strip of its component")
    strips = Strips(np.array([r["point"] for r in rows]), np.array([r["normal"] for r in rows]),
                    np.array([r["span_axis"] for r in rows]), np.array([r["b"] for r in rows]),
                    np.array([r["a"] for r in rows]), np.array([r["width"] for r in rows]),
                    np.array([r["cl_scale"] for r in rows]), np.array([r["hinge"] for r in rows]),
                    np.array([r["frac"] for r in rows]), np.array([r["kin"] for r in rows]),
                    np.array([r["inc"] for r in rows]), tuple(r["surface"] for r in rows))

    sensors = {}
    for key, s in cfg.sensors.items():
        lst = station_nodes[s.component]
        if not -len(lst) <= s.station < len(lst):
            raise InputError(f"sensors.{key}.station", s.station, f"{s.component} has {len(lst)} stations")
        sensors[key] = lst[s.station]
    lst = station_nodes[cfg.cut.component]
    if not -len(lst) <= cfg.cut.station < len(lst) - 1:
        raise InputError("cut.station", cfg.cut.station, f"{cfg.cut.component} has {len(lst)} stations; not the tip")
    cut_node = lst[cfg.cut.station]
    cut_elems, out_nodes = _outboard(beam, comp_elems[cfg.cut.component], cut_node)
    return Aircraft(cfg, beam, strips, fl, cfg.flight.gravity, b_ref, station_nodes, comp_elems, sensors, cut_node, cut_elems,
                    out_nodes, fuel_full, s_half, float(ar), cl_alpha)


def _chord_at(sa, sb, xyz, node) -> float:
    ya, yb = sa.axis[1], sb.axis[1]
    if abs(yb - ya) < 1e-12:
        return float(sa.chord)
    t = np.clip((xyz[node, 1] - ya) / (yb - ya), 0.0, 1.0)
    return float((1 - t) * sa.chord + t * sb.chord)


def _outboard(beam: BeamModel, elems: list[int], cut_node: int) -> tuple[list[int], np.ndarray]:
    """Elements of the component beyond the cut node and the nodes strictly outboard."""
    adj: dict[int, list[tuple[int, int]]] = {}
    for ie in elems:
        i, j = beam.elements[ie].nodes
        adj.setdefault(i, []).append((j, ie))
        adj.setdefault(j, []).append((i, ie))
    # walk away from the cut node in the direction of increasing |y|
    y0 = abs(beam.nodes[cut_node, 1])
    start = [(n, ie) for n, ie in adj.get(cut_node, []) if abs(beam.nodes[n, 1]) > y0]
    if len(start) != 1:
        raise ModelError("cut", cut_node, "the cut node must have exactly one outboard element")
    seen_e, seen_n, stack = [], [], [start[0]]
    while stack:
        n, ie = stack.pop()
        if ie in seen_e:
            continue
        seen_e.append(ie)
        if n != cut_node and n not in seen_n:
            seen_n.append(n)
        for m, je in adj.get(n, []):
            if je not in seen_e and m != cut_node:
                stack.append((m, je))
    return seen_e, np.array(sorted(seen_n), dtype=int)


def cut_resultant(beam: BeamModel, nodes: np.ndarray, ref_node: int) -> np.ndarray:
    """6 x n_dof operator: force and moment about ``ref_node`` of nodal loads on ``nodes``."""
    r = np.zeros((6, beam.n_dof))
    x0 = beam.nodes[ref_node]
    for n in nodes:
        d = beam.nodes[n] - x0
        sl = 6 * n
        r[0:3, sl:sl + 3] = np.eye(3)
        r[3:6, sl + 3:sl + 6] = np.eye(3)
        r[3:6, sl:sl + 3] = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
    return r


def case_modes(ac: Aircraft, case: cfgmod.MassCase) -> ModalModel:
    """All modes of one mass case: the beam FE's (section 3.2), or the user's files (``modes.file``).

    Files (a Nastran SOL103 export, say) are read with :func:`~.beam.read_modal_csv` and put
    on the beam nodes with :func:`~.beam.modal_on_nodes` (grids = beam nodes; rigid modes
    Tx, Tz, Ry about the CG of the given masses). Any problem with them is an InputError
    naming the YAML path ``modes.file[i]`` and the file.
    """
    from dzvload.aero.beam import modal_analysis, modal_on_nodes, read_modal_csv
    from dzvload.errors import DzvloadError

    cfg = ac.config
    if cfg.modes.file is None:
        return modal_analysis(ac.beam, case.fuel_fraction, None, cfg.modes.damping)
    i, fs = next(((i, f) for i, f in enumerate(cfg.modes.file) if f.mass_case == case.number), (None, None))
    if fs is None:
        raise InputError(f"{cfg.source}: modes.file", case.number, "a modal file set for this mass case")
    where = f"{cfg.source}: modes.file[{i}]"
    try:
        raw = read_modal_csv(fs.modes_csv, fs.shapes_csv, fs.masses_csv, mass_matrix_csv=fs.mass_matrix_csv)
        modal = modal_on_nodes(raw, ac.beam.nodes, ac.beam.symmetric_nodes, where)
    except DzvloadError as exc:
        if exc.where.startswith(where):
            raise
        raise InputError(f"{where}: {exc.where}", exc.value, exc.allowed) from None
    n_el = modal.n_modes - modal.n_rigid
    if cfg.modes.n_elastic > n_el:
        raise InputError(f"{cfg.source}: modes.n_elastic", cfg.modes.n_elastic,
                         f"at most the {n_el} elastic modes of modes.file[{i}] ({fs.modes_csv})")
    return modal
