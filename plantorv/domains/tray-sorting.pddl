;; tray-sorting: move objects from the table or from a tray into a tray.
;;
;; Each move is one durative action (pick + place). The arm is a resource: it is taken at the start of a
;; move and given back at its end, so one arm never does two moves at once. A tray is locked while an arm
;; works over it, so two arms never reach into the same tray at the same time; moves of different arms over
;; different trays run in parallel. Durations are static functions computed by plantorv from the metric
;; positions (see plantorv/planning/durations.py): approach/retreat time + path length / speed, in [2, 30].
;;
;; Accepts: a tray the goal sends objects into takes only those and what is in it already; a plan never
;; parks another object there (an engine would, to set a block aside, and fill the tray it must fill).
;; Room: a move into a tray needs (room ?to): the tray has a free spot for one more object and the fingers
;; (measured by plantorv/knowledge/spots.py). Taking an object out of a tray always frees a spot, so it adds
;; (room ?from). Entering does not delete (room ?to): that is optimistic (a tray is assumed to have room for
;; the next object too); if it is in fact full, execution fails that move before the arm goes down and the
;; closed loop re-plans from a fresh perception. Trays the knowledge layer did not measure start with room.
(define (domain tray-sorting)
  (:requirements :strips :typing :durative-actions :numeric-fluents)
  (:types arm item tray)
  (:predicates
    (in ?o - item ?t - tray)                 ; ?o rests inside tray ?t
    (on_table ?o - item)                     ; ?o stands on the table
    (free ?a - arm)                          ; the arm is idle
    (tray_free ?t - tray)                    ; no arm is working over the tray
    (room ?t - tray)                         ; the tray has a free spot for one more object
    (accepts ?t - tray ?o - item)            ; static: ?o may enter ?t (see Accepts above)
    (graspable ?o - item)                    ; static: the gripper can hold ?o
    (reaches_item ?a - arm ?o - item)        ; static: ?a reaches ?o where it stands on the table
    (reaches_tray ?a - arm ?t - tray))       ; static: ?a reaches tray ?t
  (:functions
    (table_to_tray ?o - item ?t - tray)      ; duration of a move of ?o from its table spot into ?t
    (tray_to_tray ?from - tray ?to - tray))  ; duration of a move between two trays

  (:durative-action move_table_to_tray
    :parameters (?a - arm ?o - item ?t - tray)
    :duration (= ?duration (table_to_tray ?o ?t))
    :condition (and (at start (free ?a))
                    (at start (on_table ?o))
                    (at start (tray_free ?t))
                    (at start (room ?t))
                    (at start (accepts ?t ?o))
                    (at start (graspable ?o))
                    (at start (reaches_item ?a ?o))
                    (at start (reaches_tray ?a ?t)))
    :effect (and (at start (not (free ?a)))
                 (at start (not (on_table ?o)))
                 (at start (not (tray_free ?t)))
                 (at end (in ?o ?t))
                 (at end (tray_free ?t))
                 (at end (free ?a))))

  (:durative-action move_tray_to_tray
    :parameters (?a - arm ?o - item ?from - tray ?to - tray)
    :duration (= ?duration (tray_to_tray ?from ?to))
    :condition (and (at start (free ?a))
                    (at start (in ?o ?from))
                    (at start (tray_free ?from))
                    (at start (tray_free ?to))
                    (at start (room ?to))
                    (at start (accepts ?to ?o))
                    (at start (graspable ?o))
                    (at start (reaches_tray ?a ?from))
                    (at start (reaches_tray ?a ?to)))
    :effect (and (at start (not (free ?a)))
                 (at start (not (in ?o ?from)))
                 (at start (not (tray_free ?from)))
                 (at start (not (tray_free ?to)))
                 (at end (in ?o ?to))
                 (at end (room ?from))
                 (at end (tray_free ?from))
                 (at end (tray_free ?to))
                 (at end (free ?a))))
)
