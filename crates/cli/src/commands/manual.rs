//! `tractive completions` and `tractive man`: the command line described for
//! the shell and for man(1), from the same definitions clap parses with.

use clap::CommandFactory;

use crate::args::Cli;

pub(crate) fn completions(shell: clap_complete::Shell, out: &mut String) -> anyhow::Result<()> {
    let mut cmd = Cli::command();
    let mut bytes = Vec::new();
    clap_complete::generate(shell, &mut cmd, "tractive", &mut bytes);
    out.push_str(&String::from_utf8(bytes)?);
    Ok(())
}

pub(crate) fn man(path: &[String], out: &mut String) -> anyhow::Result<()> {
    let mut cmd = Cli::command();
    cmd.build();
    let mut words = vec!["tractive"];
    for word in path {
        let Some(sub) = cmd.find_subcommand(word).cloned() else {
            let known: Vec<&str> = cmd
                .get_subcommands()
                .map(|c| c.get_name())
                .filter(|n| *n != "help")
                .collect();
            anyhow::bail!(
                "man: `{}` has no command `{word}`; its commands: {}",
                words.join(" "),
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            );
        };
        words.push(word);
        cmd = sub;
    }
    // The page's title is the whole path (tractive-fit-battery), as git's are.
    let cmd = cmd.name(words.join("-")).bin_name(words.join(" "));
    let mut bytes = Vec::new();
    clap_mangen::Man::new(cmd).render(&mut bytes)?;
    out.push_str(&String::from_utf8(bytes)?);
    Ok(())
}
