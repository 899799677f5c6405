-- Neovim support for .opq scenario files: filetype detection, comment string,
-- and the opq language server (`opq lsp`) started for every opq buffer.
--
-- Install: copy this file to ~/.config/nvim/lua/opq.lua, then in init.lua:
--   require("opq").setup()
-- or, with a binary that is not on PATH:
--   require("opq").setup({ cmd = { "/path/to/opq", "lsp" } })
--
-- Needs Neovim 0.8 or newer (vim.lsp.start, vim.fs).

local M = {}

local defaults = {
  -- The language server command.
  cmd = { "opq", "lsp" },
  -- Files or directories that mark the workspace root, searched upward from the
  -- buffer's file; without one, the file's own directory is the root.
  root_markers = { ".git" },
}

local function find_root(bufnr, markers)
  local file = vim.api.nvim_buf_get_name(bufnr)
  if file == "" then
    return (vim.uv or vim.loop).cwd()
  end
  local dir = vim.fs.dirname(file)
  local found = vim.fs.find(markers, { path = dir, upward = true })[1]
  if found then
    return vim.fs.dirname(found)
  end
  return dir
end

function M.setup(opts)
  local config = vim.tbl_deep_extend("force", defaults, opts or {})

  vim.filetype.add({ extension = { opq = "opq" } })

  local group = vim.api.nvim_create_augroup("opq", { clear = true })
  vim.api.nvim_create_autocmd("FileType", {
    group = group,
    pattern = "opq",
    callback = function(args)
      local bufnr = args.buf
      vim.bo[bufnr].commentstring = "// %s"
      vim.bo[bufnr].comments = "://"

      if vim.lsp.start == nil or vim.fs == nil then
        vim.notify_once("opq.lua: the opq language server needs Neovim 0.8 or newer", vim.log.levels.WARN)
        return
      end
      if vim.fn.executable(config.cmd[1]) ~= 1 then
        vim.notify_once(
          string.format(
            'opq.lua: "%s" was not found; install opq or pass setup({ cmd = { "/path/to/opq", "lsp" } })',
            config.cmd[1]
          ),
          vim.log.levels.WARN
        )
        return
      end

      vim.lsp.start({
        name = "opq",
        cmd = config.cmd,
        root_dir = find_root(bufnr, config.root_markers),
      }, { bufnr = bufnr })
    end,
  })
end

return M
