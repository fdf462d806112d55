"""The insect paper end to end: cockroach EMG -> transform -> pneumatic muscles on a
simulated Robot V coxa-trochanter joint, and the value function that compares the robot's
joint angle with the animal's."""
