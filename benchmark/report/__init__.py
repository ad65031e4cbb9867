"""Tables and figures from evaluation results: stats (seed statistics) -> tables, plots -> render
(one spec's files). Downstream of everything; imports only benchmark.specs.schema from the rest."""
