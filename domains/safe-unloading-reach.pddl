; Safe unloading by a cell (relscene, scenes with corridors): as safe-unloading-sets,
; and a block leaves by a corridor only when no present block lies in it.
; (blocks-door ?y ?x): ?y lies in the volume ?x sweeps moved out through the
; container's open side; (blocks-top ?y ?x): in the volume ?x sweeps lifted
; straight up (OBSTRUCTS, relations/corridors.py). (access ?c): the scene allows
; corridor ?c, door or top. Without support sets the group type has no
; objects and its condition holds.
(define (domain safe-unloading-reach)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions :universal-preconditions
                 :existential-preconditions :equality)
  (:types block group corridor)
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
    (access ?c - corridor))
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
    :effect (not (present ?x)))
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
    :effect (not (present ?x))))
