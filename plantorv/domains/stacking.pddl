;; stacking: blocksworld with durative pick/place actions and any number of arms.
;;
;; An arm is free or holds one block; a block can be picked only when nothing stands on it (clear).
;; Delete effects happen at the start of an action and add effects at its end, so no two arms ever use
;; the same block, and stacking onto ?y takes ?y's clear at the start (a lock on the target stack).
;; Durations are static functions computed by plantorv from the metric positions (see
;; plantorv/planning/durations.py): picks are approach + grasp + retreat, places add the path length /
;; speed from the block's spot to the target; every duration is in [2, 30].
;; A block goes onto another only where the goal puts it (stackable, static): setting one aside is a
;; put_down, never a parking on another block that a later step undoes.
(define (domain stacking)
  (:requirements :strips :typing :durative-actions :numeric-fluents)
  (:types arm block)
  (:predicates
    (on ?x - block ?y - block)          ; ?x stands on ?y
    (on_table ?x - block)               ; ?x stands on the table
    (clear ?x - block)                  ; nothing stands on ?x
    (free ?a - arm)                     ; the arm holds nothing and is idle
    (holding ?a - arm ?x - block)       ; the arm holds ?x
    (graspable ?x - block)              ; static: the gripper can hold ?x
    (stackable ?x - block ?y - block)   ; static: the goal puts ?x on ?y
    (reaches ?a - arm ?x - block))      ; static: ?a reaches the table spot of ?x's stack
  (:functions
    (pick_time ?x - block)
    (stack_time ?x - block ?y - block)
    (put_down_time ?x - block))

  (:durative-action pick_up
    :parameters (?a - arm ?x - block)
    :duration (= ?duration (pick_time ?x))
    :condition (and (at start (free ?a)) (at start (on_table ?x)) (at start (clear ?x))
                    (at start (graspable ?x)) (at start (reaches ?a ?x)))
    :effect (and (at start (not (free ?a))) (at start (not (on_table ?x))) (at start (not (clear ?x)))
                 (at end (holding ?a ?x))))

  (:durative-action unstack
    :parameters (?a - arm ?x - block ?y - block)
    :duration (= ?duration (pick_time ?x))
    :condition (and (at start (free ?a)) (at start (on ?x ?y)) (at start (clear ?x))
                    (at start (graspable ?x)) (at start (reaches ?a ?y)))
    :effect (and (at start (not (free ?a))) (at start (not (on ?x ?y))) (at start (not (clear ?x)))
                 (at end (holding ?a ?x)) (at end (clear ?y))))

  (:durative-action put_down
    :parameters (?a - arm ?x - block)
    :duration (= ?duration (put_down_time ?x))
    :condition (and (at start (holding ?a ?x)))
    :effect (and (at start (not (holding ?a ?x)))
                 (at end (on_table ?x)) (at end (clear ?x)) (at end (free ?a))))

  (:durative-action stack
    :parameters (?a - arm ?x - block ?y - block)
    :duration (= ?duration (stack_time ?x ?y))
    :condition (and (at start (holding ?a ?x)) (at start (clear ?y)) (at start (reaches ?a ?y))
                    (at start (stackable ?x ?y)))
    :effect (and (at start (not (holding ?a ?x))) (at start (not (clear ?y)))
                 (at end (on ?x ?y)) (at end (clear ?x)) (at end (free ?a))))
)
