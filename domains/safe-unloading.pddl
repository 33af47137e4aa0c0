; Safe unloading (relscene): a block may be removed only when it supports no
; block that is still present. (supports ?z ?x): removing ?z makes ?x lose static
; equilibrium (SUPP, paper III-C). (acts-on ?a ?b): ?a acts on ?b (ACT,
; Proposition 1); informative, no action depends on it.
(define (domain safe-unloading)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions :universal-preconditions)
  (:types block)
  (:predicates
    (present ?b - block)
    (static ?b - block)
    (supports ?z - block ?x - block)
    (acts-on ?a - block ?b - block))
  (:action remove
    :parameters (?x - block)
    :precondition (and (present ?x)
                       (not (static ?x))
                       (forall (?y - block) (imply (supports ?x ?y) (not (present ?y)))))
    :effect (not (present ?x))))
