; A fluent read in the duration with an argument of the wrong type: the action never applies.
(define (domain neg)
  (:requirements :typing :durative-actions :numeric-fluents)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place))
  (:functions (dist ?a - place ?b - place))
  (:durative-action move
    :parameters (?r - robot ?a - place ?b - place)
    :duration (= ?duration (dist ?r ?b))
    :condition (at start (at ?r ?a))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b)))))
