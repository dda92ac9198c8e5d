; A negative duration: restock plan names the action and its groundings at the :duration, not
; only "the search space is exhausted".
(define (domain neg)
  (:requirements :typing :durative-actions :numeric-fluents)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place))
  (:functions (dist ?a - place ?b - place))
  (:durative-action move
    :parameters (?r - robot ?a - place ?b - place)
    :duration (= ?duration -10)
    :condition (at start (at ?r ?a))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b)))))
