; Safe unloading with support sets (relscene --support-sets K): as safe-unloading,
; and a block held by redundant neighbours may not lose the last of them.
; (set-supports ?s ?x): removing every member of group ?s makes ?x lose static
; equilibrium, while no smaller part of ?s does (a minimal support set, two or
; more blocks). A member of ?s may go while ?x is present only if another
; member stays.
(define (domain safe-unloading-sets)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions :universal-preconditions
                 :existential-preconditions :equality)
  (:types block group)
  (:predicates
    (present ?b - block)
    (static ?b - block)
    (supports ?z - block ?x - block)
    (acts-on ?a - block ?b - block)
    (member ?z - block ?s - group)
    (set-supports ?s - group ?x - block))
  (:action remove
    :parameters (?x - block)
    :precondition (and (present ?x)
                       (not (static ?x))
                       (forall (?y - block) (imply (supports ?x ?y) (not (present ?y))))
                       (forall (?s - group ?y - block)
                         (imply (and (member ?x ?s) (set-supports ?s ?y) (present ?y))
                                (exists (?w - block) (and (member ?w ?s) (not (= ?w ?x)) (present ?w))))))
    :effect (not (present ?x))))
