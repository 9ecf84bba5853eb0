"""How the models are stepped: the fixed-step and Rosenbrock steppers, batches of instances,
vector lanes."""
