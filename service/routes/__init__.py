"""HTTP routes, thin: parse, authorise, hand the work to the registry or the predictor, shape the answer."""
