"""IPC-style domains and seeded problem generators for ``plantorv plan --domain --problem`` (tests and bench).

Written for plantorv in the shape of the IPC benchmarks a user might bring: classical 4-operator
blocksworld, a temporal satellite domain (slew durations from functions), a temporal driverlog domain whose
``at`` takes ``(either truck driver package)`` and whose ``walk`` moves ``(either driver)``-typed agents, and a
temporal rovers domain (navigate, sample soil, calibrate, take images, send data to the lander over one channel)
and a temporal depots domain (trucks between depots and distributors, hoists lifting crates off stacks on
pallets, loading and unloading; a three-level type hierarchy).
Each generator returns (domain text, problem text); ``size`` is the IPC problem number's scale.
"""

from __future__ import annotations

import random

BLOCKSWORLD = """(define (domain blocksworld)
  (:requirements :strips :typing)
  (:types block)
  (:predicates (on ?x - block ?y - block) (ontable ?x - block) (clear ?x - block) (handempty) (holding ?x - block))
  (:action pick-up :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))
"""

SATELLITE = """(define (domain satellite-time)
  (:requirements :strips :typing :durative-actions :fluents)
  (:types satellite direction instrument mode)
  (:predicates (on_board ?i - instrument ?s - satellite) (supports ?i - instrument ?m - mode)
               (pointing ?s - satellite ?d - direction) (power_avail ?s - satellite) (power_on ?i - instrument)
               (calibrated ?i - instrument) (have_image ?d - direction ?m - mode)
               (calibration_target ?i - instrument ?d - direction))
  (:functions (slew_time ?a - direction ?b - direction) (calibration_time ?i - instrument ?d - direction))
  (:durative-action turn_to
    :parameters (?s - satellite ?d_new - direction ?d_prev - direction)
    :duration (= ?duration (slew_time ?d_prev ?d_new))
    :condition (and (at start (pointing ?s ?d_prev)))
    :effect (and (at end (pointing ?s ?d_new)) (at start (not (pointing ?s ?d_prev)))))
  (:durative-action switch_on
    :parameters (?i - instrument ?s - satellite)
    :duration (= ?duration 2)
    :condition (and (over all (on_board ?i ?s)) (at start (power_avail ?s)))
    :effect (and (at end (power_on ?i)) (at start (not (calibrated ?i))) (at start (not (power_avail ?s)))))
  (:durative-action switch_off
    :parameters (?i - instrument ?s - satellite)
    :duration (= ?duration 1)
    :condition (and (over all (on_board ?i ?s)) (at start (power_on ?i)))
    :effect (and (at start (not (power_on ?i))) (at end (power_avail ?s))))
  (:durative-action calibrate
    :parameters (?s - satellite ?i - instrument ?d - direction)
    :duration (= ?duration (calibration_time ?i ?d))
    :condition (and (over all (on_board ?i ?s)) (over all (calibration_target ?i ?d))
                    (at start (pointing ?s ?d)) (over all (power_on ?i)) (at end (power_on ?i)))
    :effect (at end (calibrated ?i)))
  (:durative-action take_image
    :parameters (?s - satellite ?d - direction ?i - instrument ?m - mode)
    :duration (= ?duration 7)
    :condition (and (over all (calibrated ?i)) (over all (on_board ?i ?s)) (over all (supports ?i ?m))
                    (over all (power_on ?i)) (over all (pointing ?s ?d)) (at end (power_on ?i)))
    :effect (at end (have_image ?d ?m))))
"""

DRIVERLOG = """(define (domain driverlog-time)
  (:requirements :typing :durative-actions :fluents)
  (:types location truck driver package - object)
  (:predicates (at ?x - (either truck driver package) ?l - location) (in ?p - package ?t - truck)
               (driving ?d - driver ?t - truck) (link ?a - location ?b - location) (path ?a - location ?b - location)
               (empty ?t - truck))
  (:functions (time_to_walk ?a - location ?b - location) (time_to_drive ?a - location ?b - location))
  (:durative-action load_truck
    :parameters (?p - package ?t - truck ?l - location)
    :duration (= ?duration 2)
    :condition (and (over all (at ?t ?l)) (at start (at ?p ?l)))
    :effect (and (at start (not (at ?p ?l))) (at end (in ?p ?t))))
  (:durative-action unload_truck
    :parameters (?p - package ?t - truck ?l - location)
    :duration (= ?duration 2)
    :condition (and (over all (at ?t ?l)) (at start (in ?p ?t)))
    :effect (and (at start (not (in ?p ?t))) (at end (at ?p ?l))))
  (:durative-action board_truck
    :parameters (?d - driver ?t - truck ?l - location)
    :duration (= ?duration 1)
    :condition (and (over all (at ?t ?l)) (at start (at ?d ?l)) (at start (empty ?t)))
    :effect (and (at start (not (at ?d ?l))) (at end (driving ?d ?t)) (at start (not (empty ?t)))))
  (:durative-action disembark_truck
    :parameters (?d - driver ?t - truck ?l - location)
    :duration (= ?duration 1)
    :condition (and (over all (at ?t ?l)) (at start (driving ?d ?t)))
    :effect (and (at start (not (driving ?d ?t))) (at end (at ?d ?l)) (at end (empty ?t))))
  (:durative-action drive_truck
    :parameters (?t - truck ?a - location ?b - location ?d - driver)
    :duration (= ?duration (time_to_drive ?a ?b))
    :condition (and (at start (at ?t ?a)) (over all (driving ?d ?t)) (at start (link ?a ?b)))
    :effect (and (at start (not (at ?t ?a))) (at end (at ?t ?b))))
  (:durative-action walk
    :parameters (?w - (either driver) ?a - location ?b - location)
    :duration (= ?duration (time_to_walk ?a ?b))
    :condition (and (at start (at ?w ?a)) (at start (path ?a ?b)))
    :effect (and (at start (not (at ?w ?a))) (at end (at ?w ?b)))))
"""


def blocksworld(size: int, seed: int = 0) -> tuple[str, str]:
    """``size`` blocks in random towers, to be rebuilt as other random towers."""
    rng = random.Random(seed * 1000 + size)
    names = [f"b{i}" for i in range(1, size + 1)]

    def towers() -> list[list[str]]:
        order = names[:]
        rng.shuffle(order)
        out: list[list[str]] = []
        for b in order:
            if out and rng.random() < 0.6:
                out[rng.randrange(len(out))].append(b)
            else:
                out.append([b])
        return out

    init = ["(handempty)"]
    for t in towers():
        init += [f"(ontable {t[0]})", f"(clear {t[-1]})"] + [f"(on {a} {b})" for b, a in zip(t, t[1:], strict=False)]
    goal = [f"(on {a} {b})" for t in towers() for b, a in zip(t, t[1:], strict=False)]
    if not goal:
        goal = [f"(on {names[0]} {names[1]})"] if size > 1 else [f"(ontable {names[0]})"]
    problem = (f"(define (problem bw-{size}-{seed}) (:domain blocksworld)\n  (:objects {' '.join(names)} - block)\n"
               f"  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n")
    return BLOCKSWORLD, problem


def satellite(size: int, seed: int = 0) -> tuple[str, str]:
    """About ``size``/2 + 1 satellites, ``size`` + 2 directions, ``size`` images to take."""
    rng = random.Random(seed * 1000 + size)
    sats = [f"sat{i}" for i in range(max(1, size // 2 + 1))]
    dirs = [f"dir{i}" for i in range(size + 3)]
    modes = [f"mode{i}" for i in range(min(3, 1 + size // 3))]
    objs, init = [], []
    instruments = []
    for s in sats:
        init += [f"(power_avail {s})", f"(pointing {s} {rng.choice(dirs)})"]
        for k in range(rng.choice((1, 2))):
            i = f"ins_{s}_{k}"
            instruments.append(i)
            init.append(f"(on_board {i} {s})")
            target = rng.choice(dirs)
            init += [f"(calibration_target {i} {target})", f"(= (calibration_time {i} {target}) {rng.randint(3, 9)})"]
            for m in rng.sample(modes, rng.randint(1, len(modes))):
                init.append(f"(supports {i} {m})")
    supported = {m for line in init if line.startswith("(supports") for m in [line.split()[2].rstrip(")")]}
    for a in dirs:
        for b in dirs:
            if a != b:
                init.append(f"(= (slew_time {a} {b}) {rng.randint(5, 40)})")
    goal = [f"(have_image {d} {rng.choice(sorted(supported))})" for d in rng.sample(dirs, min(size, len(dirs)))]
    goal += [f"(pointing {sats[0]} {dirs[0]})"] if size % 2 else []
    objs = [f"{' '.join(sats)} - satellite", f"{' '.join(dirs)} - direction", f"{' '.join(instruments)} - instrument",
            f"{' '.join(modes)} - mode"]
    problem = (f"(define (problem sat-{size}-{seed}) (:domain satellite-time)\n  (:objects {' '.join(objs)})\n"
               f"  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n")
    return SATELLITE, problem


def driverlog(size: int, seed: int = 0) -> tuple[str, str]:
    """A ring road of ``size`` // 2 + 3 towns with footpaths, ``size`` // 4 + 1 trucks and drivers,
    ``size`` // 2 + 1 packages to deliver, and drivers to bring home."""
    rng = random.Random(seed * 1000 + size)
    towns = [f"s{i}" for i in range(size // 2 + 3)]
    trucks = [f"truck{i}" for i in range(size // 4 + 1)]
    drivers = [f"driver{i}" for i in range(size // 4 + 1)]
    packages = [f"pkg{i}" for i in range(size // 2 + 1)]
    init = []
    n = len(towns)
    for k in range(n):
        a, b = towns[k], towns[(k + 1) % n]
        t = rng.randint(5, 30)
        init += [f"(link {a} {b})", f"(link {b} {a})", f"(= (time_to_drive {a} {b}) {t})", f"(= (time_to_drive {b} {a}) {t})"]
        w = rng.randint(20, 80)
        init += [f"(path {a} {b})", f"(path {b} {a})", f"(= (time_to_walk {a} {b}) {w})", f"(= (time_to_walk {b} {a}) {w})"]
    for t in trucks:
        init += [f"(at {t} {rng.choice(towns)})", f"(empty {t})"]
    for d in drivers:
        init.append(f"(at {d} {rng.choice(towns)})")
    for p in packages:
        init.append(f"(at {p} {rng.choice(towns)})")
    goal = [f"(at {p} {rng.choice(towns)})" for p in packages] + [f"(at {drivers[0]} {rng.choice(towns)})"]
    objs = (f"{' '.join(towns)} - location {' '.join(trucks)} - truck {' '.join(drivers)} - driver "
            f"{' '.join(packages)} - package")
    problem = (f"(define (problem dlog-{size}-{seed}) (:domain driverlog-time)\n  (:objects {objs})\n"
               f"  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n")
    return DRIVERLOG, problem


ROVERS = """(define (domain rovers-time)
  (:requirements :typing :durative-actions)
  (:types rover waypoint store camera mode lander objective)
  (:predicates (at ?r - rover ?w - waypoint) (at_lander ?l - lander ?w - waypoint)
               (can_traverse ?r - rover ?a - waypoint ?b - waypoint) (available ?r - rover)
               (equipped_for_soil ?r - rover) (equipped_for_imaging ?r - rover)
               (store_of ?s - store ?r - rover) (empty ?s - store) (full ?s - store)
               (at_soil_sample ?w - waypoint) (have_soil ?r - rover ?w - waypoint) (communicated_soil ?w - waypoint)
               (visible ?a - waypoint ?b - waypoint) (channel_free ?l - lander)
               (on_board ?c - camera ?r - rover) (supports ?c - camera ?m - mode) (calibrated ?c - camera ?r - rover)
               (calibration_target ?c - camera ?o - objective) (visible_from ?o - objective ?w - waypoint)
               (have_image ?r - rover ?o - objective ?m - mode) (communicated_image ?o - objective ?m - mode))
  (:durative-action navigate
    :parameters (?r - rover ?a - waypoint ?b - waypoint)
    :duration (= ?duration 5)
    :condition (and (over all (can_traverse ?r ?a ?b)) (at start (available ?r)) (at start (at ?r ?a))
                    (over all (visible ?a ?b)))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b))))
  (:durative-action sample_soil
    :parameters (?r - rover ?s - store ?w - waypoint)
    :duration (= ?duration 10)
    :condition (and (over all (at ?r ?w)) (at start (at_soil_sample ?w)) (at start (equipped_for_soil ?r))
                    (at start (store_of ?s ?r)) (at start (empty ?s)) (at start (available ?r)))
    :effect (and (at start (not (empty ?s))) (at start (not (available ?r))) (at end (full ?s))
                 (at end (have_soil ?r ?w)) (at end (not (at_soil_sample ?w))) (at end (available ?r))))
  (:durative-action drop
    :parameters (?r - rover ?s - store)
    :duration (= ?duration 1)
    :condition (and (at start (store_of ?s ?r)) (at start (full ?s)))
    :effect (and (at end (not (full ?s))) (at end (empty ?s))))
  (:durative-action calibrate
    :parameters (?r - rover ?c - camera ?o - objective ?w - waypoint)
    :duration (= ?duration 5)
    :condition (and (at start (equipped_for_imaging ?r)) (at start (calibration_target ?c ?o))
                    (over all (at ?r ?w)) (at start (visible_from ?o ?w)) (at start (on_board ?c ?r)))
    :effect (at end (calibrated ?c ?r)))
  (:durative-action take_image
    :parameters (?r - rover ?w - waypoint ?o - objective ?c - camera ?m - mode)
    :duration (= ?duration 7)
    :condition (and (over all (calibrated ?c ?r)) (at start (on_board ?c ?r)) (over all (equipped_for_imaging ?r))
                    (over all (supports ?c ?m)) (over all (visible_from ?o ?w)) (over all (at ?r ?w)))
    :effect (and (at end (have_image ?r ?o ?m)) (at end (not (calibrated ?c ?r)))))
  (:durative-action communicate_soil_data
    :parameters (?r - rover ?l - lander ?p - waypoint ?x - waypoint ?y - waypoint)
    :duration (= ?duration 10)
    :condition (and (over all (at ?r ?x)) (over all (at_lander ?l ?y)) (at start (have_soil ?r ?p))
                    (at start (visible ?x ?y)) (at start (available ?r)) (at start (channel_free ?l)))
    :effect (and (at start (not (available ?r))) (at start (not (channel_free ?l))) (at end (channel_free ?l))
                 (at end (communicated_soil ?p)) (at end (available ?r))))
  (:durative-action communicate_image_data
    :parameters (?r - rover ?l - lander ?o - objective ?m - mode ?x - waypoint ?y - waypoint)
    :duration (= ?duration 15)
    :condition (and (over all (at ?r ?x)) (over all (at_lander ?l ?y)) (at start (have_image ?r ?o ?m))
                    (at start (visible ?x ?y)) (at start (available ?r)) (at start (channel_free ?l)))
    :effect (and (at start (not (available ?r))) (at start (not (channel_free ?l))) (at end (channel_free ?l))
                 (at end (communicated_image ?o ?m)) (at end (available ?r)))))
"""


def rovers(size: int, seed: int = 0) -> tuple[str, str]:
    """``size`` + 3 waypoints on a ring with chords (each link traversable and visible both ways), ``size`` // 5 + 1
    rovers with a store and a camera, soil samples at about a third of the waypoints, ``size`` // 3 + 1
    objectives; goal: ``size`` // 2 + 1 soil data and images sent to the lander."""
    rng = random.Random(seed * 1000 + size)
    wps = [f"wp{i}" for i in range(size + 3)]
    n = len(wps)
    links = {(wps[k], wps[(k + 1) % n]) for k in range(n)}
    links |= {(rng.choice(wps), rng.choice(wps)) for _ in range(n // 2)}
    links = {(a, b) for a, b in links if a != b}
    rovers_ = [f"rover{i}" for i in range(size // 5 + 1)]
    objectives = [f"obj{i}" for i in range(size // 3 + 1)]
    modes = ["colour", "high_res"]
    init = ["(channel_free lander0)", f"(at_lander lander0 {wps[0]})"]
    for a, b in links:
        init += [f"(visible {a} {b})", f"(visible {b} {a})"]
    for r in rovers_:
        init += [f"(at {r} {rng.choice(wps)})", f"(available {r})", f"(equipped_for_soil {r})", f"(equipped_for_imaging {r})",
                 f"(store_of store_{r} {r})", f"(empty store_{r})", f"(on_board cam_{r} {r})",
                 f"(calibration_target cam_{r} {rng.choice(objectives)})"]
        init += [f"(supports cam_{r} {m})" for m in modes]
        for a, b in links:
            init += [f"(can_traverse {r} {a} {b})", f"(can_traverse {r} {b} {a})"]
    soil = sorted(rng.sample(wps[1:], max(1, n // 3)))
    init += [f"(at_soil_sample {w})" for w in soil]
    for o in objectives:
        init += [f"(visible_from {o} {w})" for w in rng.sample(wps, 2)]
    goal = [f"(communicated_soil {w})" for w in soil[: size // 2 + 1]]
    goal += [f"(communicated_image {o} {rng.choice(modes)})" for o in objectives[: size // 4 + 1]]
    objs = (f"{' '.join(rovers_)} - rover {' '.join(wps)} - waypoint {' '.join('store_' + r for r in rovers_)} - store "
            f"{' '.join('cam_' + r for r in rovers_)} - camera {' '.join(modes)} - mode lander0 - lander "
            f"{' '.join(objectives)} - objective")
    problem = (f"(define (problem rovers-{size}-{seed}) (:domain rovers-time)\n  (:objects {objs})\n"
               f"  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n")
    return ROVERS, problem


DEPOTS = """(define (domain depots-time)
  (:requirements :typing :durative-actions)
  (:types place locatable - object
          depot distributor - place
          truck hoist surface - locatable
          pallet crate - surface)
  (:predicates (at ?x - locatable ?p - place) (on ?c - crate ?s - surface) (in ?c - crate ?t - truck)
               (lifting ?h - hoist ?c - crate) (available ?h - hoist) (clear ?s - surface))
  (:durative-action drive
    :parameters (?t - truck ?from - place ?to - place)
    :duration (= ?duration 10)
    :condition (at start (at ?t ?from))
    :effect (and (at start (not (at ?t ?from))) (at end (at ?t ?to))))
  (:durative-action lift
    :parameters (?h - hoist ?c - crate ?s - surface ?p - place)
    :duration (= ?duration 1)
    :condition (and (over all (at ?h ?p)) (at start (available ?h)) (at start (at ?c ?p)) (at start (on ?c ?s))
                    (at start (clear ?c)))
    :effect (and (at start (not (at ?c ?p))) (at start (lifting ?h ?c)) (at start (not (clear ?c)))
                 (at start (not (available ?h))) (at start (clear ?s)) (at start (not (on ?c ?s)))))
  (:durative-action drop
    :parameters (?h - hoist ?c - crate ?s - surface ?p - place)
    :duration (= ?duration 1)
    :condition (and (over all (at ?h ?p)) (over all (at ?s ?p)) (over all (clear ?s)) (over all (lifting ?h ?c)))
    :effect (and (at end (available ?h)) (at end (not (lifting ?h ?c))) (at end (at ?c ?p)) (at end (not (clear ?s)))
                 (at end (clear ?c)) (at end (on ?c ?s))))
  (:durative-action load
    :parameters (?h - hoist ?c - crate ?t - truck ?p - place)
    :duration (= ?duration 3)
    :condition (and (over all (at ?h ?p)) (over all (at ?t ?p)) (over all (lifting ?h ?c)))
    :effect (and (at end (not (lifting ?h ?c))) (at end (in ?c ?t)) (at end (available ?h))))
  (:durative-action unload
    :parameters (?h - hoist ?c - crate ?t - truck ?p - place)
    :duration (= ?duration 4)
    :condition (and (over all (at ?h ?p)) (over all (at ?t ?p)) (at start (available ?h)) (at start (in ?c ?t)))
    :effect (and (at start (not (in ?c ?t))) (at start (not (available ?h))) (at start (lifting ?h ?c)))))
"""


def depots(size: int, seed: int = 0) -> tuple[str, str]:
    """``size`` // 8 + 1 depots and ``size`` // 8 + 2 distributors, each with a hoist and a pallet, ``size`` // 4
    more pallets, ``size`` // 10 + 2 trucks, ``size`` + 1 crates stacked at random on the pallets; goal: about
    two thirds of the crates in other random stacks."""
    rng = random.Random(seed * 1000 + size)
    depots_ = [f"depot{i}" for i in range(size // 8 + 1)]
    dists = [f"distributor{i}" for i in range(size // 8 + 2)]
    places = depots_ + dists
    trucks = [f"truck{i}" for i in range(size // 10 + 2)]
    hoists = [f"hoist{i}" for i in range(len(places))]
    pallets = [f"pallet{i}" for i in range(len(places) + size // 4)]
    crates = [f"crate{i}" for i in range(size + 1)]
    where = {p: places[i] if i < len(places) else rng.choice(places) for i, p in enumerate(pallets)}
    init = [f"(at {t} {rng.choice(places)})" for t in trucks]
    init += [f"(at {h} {p})" for h, p in zip(hoists, places, strict=True)] + [f"(available {h})" for h in hoists]
    init += [f"(at {p} {where[p]})" for p in pallets]
    top = {p: p for p in pallets}
    for c in crates:
        p = rng.choice(pallets)
        init += [f"(at {c} {where[p]})", f"(on {c} {top[p]})"]
        top[p] = c
    init += [f"(clear {s})" for s in top.values()]
    goal_top = {p: p for p in pallets}
    goal = []
    for c in rng.sample(crates, max(1, 2 * len(crates) // 3)):
        p = rng.choice(pallets)
        goal.append(f"(on {c} {goal_top[p]})")
        goal_top[p] = c
    objs = (f"{' '.join(depots_)} - depot {' '.join(dists)} - distributor {' '.join(trucks)} - truck "
            f"{' '.join(hoists)} - hoist {' '.join(pallets)} - pallet {' '.join(crates)} - crate")
    problem = (f"(define (problem depots-{size}-{seed}) (:domain depots-time)\n  (:objects {objs})\n"
               f"  (:init {' '.join(init)})\n  (:goal (and {' '.join(goal)})))\n")
    return DEPOTS, problem


SUITES = {"blocksworld": blocksworld, "satellite": satellite, "driverlog": driverlog, "rovers": rovers,
          "depots": depots}
