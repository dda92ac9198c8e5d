; A variable whose type can never be what a condition atom needs: the action never applies, and
; restock plan says so at the atom when it finds no plan.
(define (domain neg)
  (:requirements :typing :durative-actions :numeric-fluents)
  (:types robot place)
  (:predicates (at ?r - robot ?p - place))
  (:functions (dist ?a - place ?b - place))
  (:durative-action move
    :parameters (?r - robot ?a - place ?b - place)
    :duration (= ?duration 10)
    :condition (and (at start (at ?r ?a)) (at start (at ?a ?r)))
    :effect (and (at start (not (at ?r ?a))) (at end (at ?r ?b)))))
