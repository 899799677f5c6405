// VS Code client for the opq language server (`opq lsp`, spoken over stdio).

import * as fs from 'fs';
import * as os from 'os';
import * as path from 'path';
import * as vscode from 'vscode';
import {
  LanguageClient,
  LanguageClientOptions,
  ServerOptions,
  TransportKind,
} from 'vscode-languageclient/node';

let client: LanguageClient | undefined;
let output: vscode.OutputChannel | undefined;

export async function activate(context: vscode.ExtensionContext): Promise<void> {
  output = vscode.window.createOutputChannel('opq');
  context.subscriptions.push(output);

  context.subscriptions.push(
    vscode.workspace.onDidChangeConfiguration(async (event) => {
      if (event.affectsConfiguration('opq.server.path')) {
        await stopClient();
        await startClient();
      }
    }),
  );

  await startClient();
}

export async function deactivate(): Promise<void> {
  await stopClient();
}

/** The configured `opq.server.path`, with `~` expanded and a relative path with a
 *  directory part (such as `./target/release/opq`) taken from the first workspace folder. */
function serverCommand(): string {
  const configured = vscode.workspace
    .getConfiguration('opq')
    .get<string>('server.path', 'opq')
    .trim();
  let command = configured === '' ? 'opq' : configured;
  if (command === '~' || command.startsWith('~/')) {
    command = path.join(os.homedir(), command.slice(1));
  }
  const hasDirectory = command.includes('/') || command.includes('\\');
  const folder = vscode.workspace.workspaceFolders?.[0];
  if (hasDirectory && !path.isAbsolute(command) && folder !== undefined) {
    command = path.join(folder.uri.fsPath, command);
  }
  return command;
}

/** Whether `command` names an executable file, directly or through PATH. */
function isExecutable(command: string): boolean {
  const runnable = (file: string): boolean => {
    try {
      fs.accessSync(file, process.platform === 'win32' ? fs.constants.F_OK : fs.constants.X_OK);
      return fs.statSync(file).isFile();
    } catch {
      return false;
    }
  };
  const extensions =
    process.platform === 'win32'
      ? ['', ...(process.env.PATHEXT ?? '.EXE;.CMD;.BAT').split(';').filter((e) => e !== '')]
      : [''];
  const candidates = (base: string): string[] => extensions.map((ext) => base + ext);
  if (path.isAbsolute(command) || command.includes('/') || command.includes('\\')) {
    return candidates(command).some(runnable);
  }
  const dirs = (process.env.PATH ?? '').split(path.delimiter).filter((d) => d !== '');
  return dirs.some((dir) => candidates(path.join(dir, command)).some(runnable));
}

async function startClient(): Promise<void> {
  const command = serverCommand();
  if (!isExecutable(command)) {
    void reportStartFailure(command, new Error('ENOENT'));
    return;
  }
  const serverOptions: ServerOptions = {
    command,
    args: ['lsp'],
    transport: TransportKind.stdio,
  };
  const clientOptions: LanguageClientOptions = {
    documentSelector: [{ scheme: 'file', language: 'opq' }],
    outputChannel: output,
  };
  // The id `opq` makes the client read its trace level from `opq.trace.server`.
  const candidate = new LanguageClient('opq', 'opq language server', serverOptions, clientOptions);
  try {
    await candidate.start();
    client = candidate;
  } catch (error) {
    await candidate.dispose().catch(() => undefined);
    // Not awaited: activation must not wait for the user to dismiss the notification.
    void reportStartFailure(command, error);
  }
}

async function stopClient(): Promise<void> {
  const running = client;
  client = undefined;
  if (running !== undefined) {
    await running.stop().catch(() => undefined);
  }
}

async function reportStartFailure(command: string, error: unknown): Promise<void> {
  const reason = error instanceof Error ? error.message : String(error);
  const missing = /ENOENT/.test(reason);
  const message = missing
    ? `opq: the language server could not be started because "${command}" was not found or is not executable. ` +
      'Install opq (cargo install --path . in the opq repository) or set "opq.server.path" to the opq binary.'
    : `opq: the language server "${command} lsp" could not be started: ${reason}`;
  output?.appendLine(message);
  const openSettings = 'Open Settings';
  const choice = await vscode.window.showErrorMessage(message, openSettings);
  if (choice === openSettings) {
    await vscode.commands.executeCommand('workbench.action.openSettings', 'opq.server.path');
  }
}
