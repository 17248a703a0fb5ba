use super::*;

#[test]
fn optimal_text_follows_the_sign_of_the_travel() {
    for (e, toward, moves, not) in [
        (-0.15, "−x", "x falls", "x grows"),
        (0.15, "+x", "x grows", "x falls"),
    ] {
        let s = json!({"efficiency_x": e, "displacement_optimal": [e, 0.0, 0.0],
                       "cost": 1.0, "status": "converged", "iterations": 3});
        let mut html = String::new();
        html_optimal(&mut html, &s);
        assert!(html.contains(&format!("towards {toward}")), "{html}");
        assert!(html.contains(moves) && !html.contains(not), "{e}: {html}");
    }
}
