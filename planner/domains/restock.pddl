;; restock's clean restocking domain.
;;
;; Where a product belongs is knowledge, not action structure: the store's rules derive
;; (store-in ?p ?t) and the problem states it, so one place action serves every table, and a new
;; table kind needs no new action. Negative preconditions replace the twin predicates; nothing
;; limits how often a robot moves; any number of robots work side by side.
;;
;; Durations are knowledge too: the rules derive each move's time from the waypoints' distance
;; and the base's limits, and pick and place times from the arm's motion phases. Each table has
;; a number of free slots; a place takes one, a pick frees one, so no table is overfilled.
(define (domain restock)
  (:requirements :strips :typing :negative-preconditions :durative-actions :numeric-fluents)
  (:types robot waypoint table product)
  (:predicates
    (robot-at ?r - robot ?w - waypoint)
    (table-at ?t - table ?w - waypoint)
    (on ?p - product ?t - table)
    (holding ?r - robot ?p - product)
    (loaded ?r - robot)                 ; the gripper holds a product
    (store-in ?p - product ?t - table)  ; derived by the store's rules
    (placed ?p - product))
  (:functions
    (travel-time ?from ?to - waypoint)  ; seconds, derived by the rules
    (pick-time)
    (place-time)
    (free-slots ?t - table))

  (:durative-action move
    :parameters (?r - robot ?from ?to - waypoint)
    :duration (= ?duration (travel-time ?from ?to))
    :condition (and (at start (robot-at ?r ?from)))
    :effect (and (at start (not (robot-at ?r ?from))) (at end (robot-at ?r ?to))))

  (:durative-action pick
    :parameters (?r - robot ?p - product ?t - table ?w - waypoint)
    :duration (= ?duration (pick-time))
    :condition (and (at start (on ?p ?t)) (at start (not (loaded ?r))) (at start (not (placed ?p)))
                    (over all (table-at ?t ?w)) (over all (robot-at ?r ?w)))
    :effect (and (at start (not (on ?p ?t))) (at start (loaded ?r)) (at end (holding ?r ?p))
                 (at end (increase (free-slots ?t) 1))))

  (:durative-action place
    :parameters (?r - robot ?p - product ?t - table ?w - waypoint)
    :duration (= ?duration (place-time))
    :condition (and (at start (holding ?r ?p)) (at start (store-in ?p ?t)) (at start (>= (free-slots ?t) 1))
                    (over all (table-at ?t ?w)) (over all (robot-at ?r ?w)))
    :effect (and (at start (not (holding ?r ?p))) (at start (decrease (free-slots ?t) 1))
                 (at end (on ?p ?t)) (at end (placed ?p)) (at end (not (loaded ?r))))))
