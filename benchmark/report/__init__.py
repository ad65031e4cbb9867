"""Tables and figures from evaluation results: stats (seed statistics) -> tables, plots -> render
(one spec's files). Downstream of everything; imports only benchmark.specs (the schema, plans,
records and the paper's numbers) and the skills' Wilson interval from the rest."""
