"""Problem files shipped with spring_opt (installed as the package ``spring_opt.problems``)."""
