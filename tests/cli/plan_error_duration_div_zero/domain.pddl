; A duration dividing by zero for every grounding: named with the values, at the :duration.
(define (domain neg)
  (:requirements :typing :durative-actions :numeric-fluents)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place))
  (:functions (dist ?a - place ?b - place))
  (:durative-action move
    :parameters (?r - robot ?a - place ?b - place)
    :duration (= ?duration (/ 10 (dist ?a ?b)))
    :condition (at start (at ?r ?a))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b)))))
