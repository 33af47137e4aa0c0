; Safe unloading by a cell (relscene, scenes with corridors): as safe-unloading-sets,
; and a block leaves by a corridor only when no present block lies in it.
; (blocks-door ?y ?x): ?y lies in the volume ?x sweeps moved out through the
; container's open side; (blocks-top ?y ?x): in the volume ?x sweeps lifted
; straight up (OBSTRUCTS, relations/corridors.py). (access ?c): the scene allows
; corridor ?c, door or top. Without support sets the group type has no
; objects and its condition holds.
; Group steps (relscene --together K): (in ?x ?u) puts ?x in unit ?u, a group of
; blocks taken out at once (a support cycle, a support set with its target, a
; block with one it supports). A unit goes when each member is present, no
; present block outside it loses support by it, and the corridor is free outside
; it. A single removal costs 1, a group step (group-cost), more than every
; single removal together: a cost-optimal plan has the fewest group steps.
(define (domain safe-unloading-together)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions :universal-preconditions
                 :existential-preconditions :equality
                 :conditional-effects :action-costs)
  (:types block group unit corridor)
  (:constants door top - corridor)
  (:predicates
    (present ?b - block)
    (static ?b - block)
    (supports ?z - block ?x - block)
    (acts-on ?a - block ?b - block)
    (member ?z - block ?s - group)
    (set-supports ?s - group ?x - block)
    (blocks-door ?y - block ?x - block)
    (blocks-top ?y - block ?x - block)
    (access ?c - corridor)
    (in ?x - block ?u - unit))
  (:functions (total-cost) (group-cost))
  (:action remove-door
    :parameters (?x - block)
    :precondition (and (access door)
                       (present ?x)
                       (not (static ?x))
                       (forall (?y - block) (imply (supports ?x ?y) (not (present ?y))))
                       (forall (?s - group ?y - block)
                         (imply (and (member ?x ?s) (set-supports ?s ?y) (present ?y))
                                (exists (?w - block) (and (member ?w ?s) (not (= ?w ?x)) (present ?w)))))
                       (forall (?y - block) (imply (blocks-door ?y ?x) (not (present ?y)))))
    :effect (and (not (present ?x)) (increase (total-cost) 1)))
  (:action remove-top
    :parameters (?x - block)
    :precondition (and (access top)
                       (present ?x)
                       (not (static ?x))
                       (forall (?y - block) (imply (supports ?x ?y) (not (present ?y))))
                       (forall (?s - group ?y - block)
                         (imply (and (member ?x ?s) (set-supports ?s ?y) (present ?y))
                                (exists (?w - block) (and (member ?w ?s) (not (= ?w ?x)) (present ?w)))))
                       (forall (?y - block) (imply (blocks-top ?y ?x) (not (present ?y)))))
    :effect (and (not (present ?x)) (increase (total-cost) 1)))
  (:action remove-together-door
    :parameters (?u - unit)
    :precondition (and (access door)
                       (forall (?x - block) (imply (in ?x ?u) (and (present ?x) (not (static ?x)))))
                       (forall (?x - block ?y - block) (imply (and (in ?x ?u) (supports ?x ?y) (present ?y)) (in ?y ?u)))
                       (forall (?x - block ?s - group ?y - block)
                         (imply (and (in ?x ?u) (member ?x ?s) (set-supports ?s ?y) (present ?y) (not (in ?y ?u)))
                                (exists (?w - block) (and (member ?w ?s) (not (in ?w ?u)) (present ?w)))))
                       (forall (?x - block ?y - block) (imply (and (in ?x ?u) (blocks-door ?y ?x) (present ?y)) (in ?y ?u))))
    :effect (and (forall (?x - block) (when (in ?x ?u) (not (present ?x)))) (increase (total-cost) (group-cost))))
  (:action remove-together-top
    :parameters (?u - unit)
    :precondition (and (access top)
                       (forall (?x - block) (imply (in ?x ?u) (and (present ?x) (not (static ?x)))))
                       (forall (?x - block ?y - block) (imply (and (in ?x ?u) (supports ?x ?y) (present ?y)) (in ?y ?u)))
                       (forall (?x - block ?s - group ?y - block)
                         (imply (and (in ?x ?u) (member ?x ?s) (set-supports ?s ?y) (present ?y) (not (in ?y ?u)))
                                (exists (?w - block) (and (member ?w ?s) (not (in ?w ?u)) (present ?w)))))
                       (forall (?x - block ?y - block) (imply (and (in ?x ?u) (blocks-top ?y ?x) (present ?y)) (in ?y ?u))))
    :effect (and (forall (?x - block) (when (in ?x ?u) (not (present ?x)))) (increase (total-cost) (group-cost)))))
