;; tabletop: trays, stacks and table regions (e.g. "between the trays") in one domain, any number of arms.
;;
;; Pick/place semantics as in `stacking`: an arm is free or holds one item. Items can be picked from the
;; table, from a region of the table, from a tray or from another item, and placed into a tray, on an
;; item, into a region or back on the table. Trays and regions are locked while an arm works over them,
;; so two arms act in parallel only when they need different items and different trays/regions.
;; (Flat types on purpose: pytamer rejects a tray where a supertype `place` is expected.)
;; (off_region ?o) marks an item on the table outside every named region; it keeps at_region exact
;; without negative preconditions (which LPG does not accept).
;; Durations are static functions computed by plantorv from the metric positions (see
;; plantorv/planning/durations.py); every duration is in [2, 30].
;; Accepts: a tray the goal sends objects into takes only those and what is in it already; a plan never
;; parks another object there (an engine would, to set a block aside, and fill the tray it must fill).
;; Stackable: an item goes onto another only where the goal puts it (stackable, static); setting one aside
;; is a put_down (an engine would park it on another block, and undo that later).
;; Room: put_in_tray needs (room ?t): the tray has a free spot for one more object and the fingers
;; (measured by plantorv/knowledge/spots.py). pick_from_tray always frees a spot, so it adds (room ?t).
;; Putting in does not delete (room ?t): that is optimistic (the tray is assumed to have room for the next
;; object too); if it is in fact full, execution fails that place before the arm goes down and the closed
;; loop re-plans from a fresh perception. Trays the knowledge layer did not measure start with room.
;; Access: an item whose every grasp the open fingers would touch a neighbour with (knowledge's hemmed/1)
;; starts without (grip_free ?o); picking a neighbour that frees it (frees/2) with pick_from_table_freeing
;; or pick_from_tray_freeing adds it. An item between two neighbours, which only moving both frees
;; (knowledge's opens/3), is reached in two picks: the first (pick_from_table_opening or
;; pick_from_tray_opening) leaves the other neighbour freeing it, the second frees it.
;; (plantorv leaves the two opening actions out of problems that state no opens facts.)
(define (domain tabletop)
  (:requirements :strips :typing :durative-actions :numeric-fluents)
  (:types arm item tray region)
  (:predicates
    (in ?o - item ?t - tray)                  ; ?o rests inside tray ?t
    (on ?x - item ?y - item)                  ; ?x stands on ?y
    (on_table ?o - item)                      ; ?o stands on the table (maybe inside a region)
    (at_region ?o - item ?r - region)         ; ?o stands on the table inside region ?r
    (off_region ?o - item)                    ; ?o is outside every named region
    (clear ?o - item)                         ; nothing stands on ?o
    (free ?a - arm)                           ; the arm holds nothing and is idle
    (holding ?a - arm ?o - item)              ; the arm holds ?o
    (tray_free ?t - tray)                     ; no arm is working over the tray
    (region_free ?r - region)                 ; no arm is working over the region
    (room ?t - tray)                          ; the tray has a free spot for one more object
    (accepts ?t - tray ?o - item)             ; static: ?o may be put in ?t (see Accepts above)
    (stackable ?x - item ?y - item)           ; static: the goal puts ?x on ?y (see Stackable above)
    (graspable ?o - item)                     ; static: the gripper can hold ?o
    (grip_free ?o - item)                     ; the open fingers can reach ?o between its neighbours
    (frees ?n - item ?o - item)               ; with ?n moved away, ?o has a clear grasp
    (opens ?n - item ?m - item ?o - item)     ; static: with ?n moved away, (frees ?m ?o)
    (reaches ?a - arm ?o - item)              ; static: ?a reaches the table spot of ?o's stack
    (reaches_tray ?a - arm ?t - tray)         ; static: ?a reaches the tray
    (reaches_region ?a - arm ?r - region))    ; static: ?a reaches the region
  (:functions
    (pick_time ?o - item)
    (tray_time ?o - item ?t - tray)
    (stack_time ?x - item ?y - item)
    (region_time ?o - item ?r - region)
    (put_down_time ?o - item))

  (:durative-action pick_from_table
    :parameters (?a - arm ?o - item)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (on_table ?o)) (at start (off_region ?o))
                    (at start (clear ?o)) (at start (graspable ?o)) (at start (grip_free ?o))
                    (at start (reaches ?a ?o)))
    :effect (and (at start (not (free ?a))) (at start (not (on_table ?o))) (at start (not (clear ?o)))
                 (at end (holding ?a ?o))))

  ;; Access: taking ?o off the table also opens a grasp of the neighbour ?h it hemmed in.
  (:durative-action pick_from_table_freeing
    :parameters (?a - arm ?o - item ?h - item)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (on_table ?o)) (at start (off_region ?o))
                    (at start (clear ?o)) (at start (graspable ?o)) (at start (grip_free ?o))
                    (at start (frees ?o ?h)) (at start (reaches ?a ?o)))
    :effect (and (at start (not (free ?a))) (at start (not (on_table ?o))) (at start (not (clear ?o)))
                 (at end (holding ?a ?o)) (at end (grip_free ?h))))

  ;; Access, two neighbours: taking ?o off the table leaves ?m the last one between the fingers and ?h.
  (:durative-action pick_from_table_opening
    :parameters (?a - arm ?o - item ?m - item ?h - item)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (on_table ?o)) (at start (off_region ?o))
                    (at start (clear ?o)) (at start (graspable ?o)) (at start (grip_free ?o))
                    (at start (opens ?o ?m ?h)) (at start (reaches ?a ?o)))
    :effect (and (at start (not (free ?a))) (at start (not (on_table ?o))) (at start (not (clear ?o)))
                 (at end (holding ?a ?o)) (at end (frees ?m ?h))))

  (:durative-action pick_from_region
    :parameters (?a - arm ?o - item ?r - region)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (on_table ?o)) (at start (at_region ?o ?r))
                    (at start (clear ?o)) (at start (region_free ?r)) (at start (graspable ?o))
                    (at start (grip_free ?o)) (at start (reaches_region ?a ?r)))
    :effect (and (at start (not (free ?a))) (at start (not (on_table ?o))) (at start (not (clear ?o)))
                 (at start (not (at_region ?o ?r))) (at start (not (region_free ?r)))
                 (at end (off_region ?o)) (at end (region_free ?r)) (at end (holding ?a ?o))))

  (:durative-action pick_from_tray
    :parameters (?a - arm ?o - item ?t - tray)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (in ?o ?t)) (at start (clear ?o))
                    (at start (tray_free ?t)) (at start (graspable ?o)) (at start (grip_free ?o))
                    (at start (reaches_tray ?a ?t)))
    :effect (and (at start (not (free ?a))) (at start (not (in ?o ?t))) (at start (not (clear ?o)))
                 (at start (not (tray_free ?t)))
                 (at end (tray_free ?t)) (at end (room ?t)) (at end (holding ?a ?o))))

  (:durative-action pick_from_tray_freeing
    :parameters (?a - arm ?o - item ?t - tray ?h - item)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (in ?o ?t)) (at start (clear ?o))
                    (at start (tray_free ?t)) (at start (graspable ?o)) (at start (grip_free ?o)) (at start (frees ?o ?h))
                    (at start (reaches_tray ?a ?t)))
    :effect (and (at start (not (free ?a))) (at start (not (in ?o ?t))) (at start (not (clear ?o)))
                 (at start (not (tray_free ?t)))
                 (at end (tray_free ?t)) (at end (room ?t)) (at end (holding ?a ?o)) (at end (grip_free ?h))))

  (:durative-action pick_from_tray_opening
    :parameters (?a - arm ?o - item ?t - tray ?m - item ?h - item)
    :duration (= ?duration (pick_time ?o))
    :condition (and (at start (free ?a)) (at start (in ?o ?t)) (at start (clear ?o))
                    (at start (tray_free ?t)) (at start (graspable ?o)) (at start (grip_free ?o)) (at start (opens ?o ?m ?h))
                    (at start (reaches_tray ?a ?t)))
    :effect (and (at start (not (free ?a))) (at start (not (in ?o ?t))) (at start (not (clear ?o)))
                 (at start (not (tray_free ?t)))
                 (at end (tray_free ?t)) (at end (room ?t)) (at end (holding ?a ?o)) (at end (frees ?m ?h))))

  (:durative-action unstack
    :parameters (?a - arm ?x - item ?y - item)
    :duration (= ?duration (pick_time ?x))
    :condition (and (at start (free ?a)) (at start (on ?x ?y)) (at start (clear ?x))
                    (at start (graspable ?x)) (at start (reaches ?a ?y)))
    :effect (and (at start (not (free ?a))) (at start (not (on ?x ?y))) (at start (not (clear ?x)))
                 (at end (holding ?a ?x)) (at end (clear ?y))))

  (:durative-action put_in_tray
    :parameters (?a - arm ?o - item ?t - tray)
    :duration (= ?duration (tray_time ?o ?t))
    :condition (and (at start (holding ?a ?o)) (at start (tray_free ?t)) (at start (room ?t))
                    (at start (accepts ?t ?o)) (at start (reaches_tray ?a ?t)))
    :effect (and (at start (not (holding ?a ?o))) (at start (not (tray_free ?t)))
                 (at end (in ?o ?t)) (at end (clear ?o)) (at end (tray_free ?t)) (at end (free ?a))))

  (:durative-action stack
    :parameters (?a - arm ?x - item ?y - item)
    :duration (= ?duration (stack_time ?x ?y))
    :condition (and (at start (holding ?a ?x)) (at start (clear ?y)) (at start (reaches ?a ?y))
                    (at start (stackable ?x ?y)))
    :effect (and (at start (not (holding ?a ?x))) (at start (not (clear ?y)))
                 (at end (on ?x ?y)) (at end (clear ?x)) (at end (free ?a))))

  (:durative-action put_in_region
    :parameters (?a - arm ?o - item ?r - region)
    :duration (= ?duration (region_time ?o ?r))
    :condition (and (at start (holding ?a ?o)) (at start (off_region ?o)) (at start (region_free ?r))
                    (at start (reaches_region ?a ?r)))
    :effect (and (at start (not (holding ?a ?o))) (at start (not (off_region ?o)))
                 (at start (not (region_free ?r)))
                 (at end (on_table ?o)) (at end (at_region ?o ?r)) (at end (clear ?o))
                 (at end (region_free ?r)) (at end (free ?a))))

  (:durative-action put_down
    :parameters (?a - arm ?o - item)
    :duration (= ?duration (put_down_time ?o))
    :condition (and (at start (holding ?a ?o)) (at start (off_region ?o)))
    :effect (and (at start (not (holding ?a ?o)))
                 (at end (on_table ?o)) (at end (clear ?o)) (at end (free ?a))))
)
