(define (problem p) (:domain neg)
  (:objects r1 - robot a b - place)
  (:init (at r1 a) (= (dist a b) 0) (= (dist b a) 0) (= (dist a a) 0) (= (dist b b) 0))
  (:goal (at r1 b)))
